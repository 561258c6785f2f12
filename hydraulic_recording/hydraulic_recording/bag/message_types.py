"""Message types for bags: the ROS 2 Jazzy standard types, and a type with every type it uses
registered from its ``.msg`` text (the recorder's, a bag's own definitions)."""

from __future__ import annotations

from typing import Callable, Iterable

from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

from hydraulic_recording.bag.errors import BagError

__all__ = ['default_typestore', 'register_type', 'definition_store']

_BASE_TYPES = {'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16', 'uint16',
               'int32', 'uint32', 'int64', 'uint64', 'string', 'wstring'}


def default_typestore() -> Typestore:
    """The ROS 2 Jazzy standard message types."""
    return get_typestore(Stores.ROS2_JAZZY)


def _referenced_types(fielddefs) -> Iterable[str]:
    for _name, (_kind, detail) in fielddefs:
        # detail is a type name, or (type, size) for base types, or ((kind, type), count).
        candidates = [detail]
        while candidates:
            item = candidates.pop()
            if isinstance(item, str):
                if item not in _BASE_TYPES and '/' in item:
                    yield item
            elif isinstance(item, tuple):
                candidates.extend(item)


def register_type(typestore: Typestore, msgtype: str,
                  find_definition: Callable[[str], str]) -> None:
    """Make ``msgtype`` (``pkg/msg/Name``) and every type it uses known to ``typestore``.

    ``find_definition(msgtype)`` returns the ``.msg`` text of a type the store lacks.
    """
    pending = [msgtype]
    while pending:
        name = pending.pop()
        if name in typestore.fielddefs:
            continue
        try:
            text = find_definition(name)
        except (OSError, LookupError) as error:
            raise BagError(f'no message definition for {name}: {error}') from error
        types = get_types_from_msg(text, name)
        typestore.register(types)
        for _constants, fielddefs in types.values():
            pending.extend(t for t in _referenced_types(fielddefs)
                           if t not in typestore.fielddefs)


def definition_store(msgtype: str, msgdef: str) -> Typestore:
    """A typestore of ``msgtype`` alone, from its ``.msg`` text (a definition a bag carries)."""
    store = get_typestore(Stores.EMPTY)
    store.register(get_types_from_msg(msgdef, msgtype))
    return store
