"""Message types for bags: the ROS 2 Jazzy standard types, a type with every type it uses
registered from its ``.msg`` text (the recorder's, a bag's own definitions), and the message
definition a bag stores for a topic, as rosbag2 writes it (:func:`full_definition`)."""

from __future__ import annotations

import re
from typing import Callable, Iterable

from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

from hydraulic_recording.bag.errors import BagError

__all__ = ['default_typestore', 'register_type', 'definition_store', 'full_definition',
           'DEFINITION_DELIMITER']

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


#: What separates the types of a stored definition (rosbag2's ``ros2msg`` encoding).
DEFINITION_DELIMITER = '=' * 80 + '\n'
# The type of a field or constant line ("std_msgs/Header" in "std_msgs/Header header  # ..."),
# as rosbag2's local_message_definition_source matches it.
_FIELD_TYPE = re.compile(r'(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+')
_PRIMITIVES = _BASE_TYPES - {'wstring'}


def _dependencies(text: str, package: str) -> list[str]:
    found = set()
    for match in _FIELD_TYPE.finditer(text):
        name = match.group(1)
        if name not in _PRIMITIVES:
            found.add(name if '/' in name else f'{package}/{name}')
    return sorted(found)


def full_definition(msgtype: str, read_msg: Callable[[str, str], str]) -> str:
    """The definition rosbag2 (Jazzy) stores for ``msgtype`` (``pkg/msg/Name``): its ``.msg``
    text as written, comments included, then each type it uses, depth first in sorted order,
    each once, after ``=`` * 80 and ``MSG: pkg/Name``.

    Parameters
    ----------
    msgtype : str
        ``pkg/msg/Name``.
    read_msg : callable
        ``read_msg(package, name)`` returns the text of ``<share of package>/msg/<name>.msg``;
        it raises ``OSError`` or ``LookupError`` if there is none.

    Raises
    ------
    BagError
        If a ``.msg`` file of the type or of one it uses cannot be read.
    """
    seen: set[str] = set()

    def text_of(package: str, name: str) -> str:
        try:
            return read_msg(package, name)
        except (OSError, LookupError) as error:
            raise BagError(f'no message definition for {package}/msg/{name}: {error}') \
                from error

    def expand(package: str, name: str, depth: int) -> str:
        if depth <= 0:
            raise BagError(f'the definition of {msgtype} nests too deep')
        text = text_of(package, name)
        out = text
        for dependency in _dependencies(text, package):
            if dependency not in seen:
                seen.add(dependency)
                dep_package, dep_name = dependency.split('/')[0], dependency.split('/')[-1]
                out += '\n' + DEFINITION_DELIMITER + f'MSG: {dependency}\n' + \
                    expand(dep_package, dep_name, depth - 1)
        return out

    package, _kind, name = msgtype.split('/')
    return expand(package, name, 50)


def definition_store(msgtype: str, msgdef: str) -> Typestore:
    """A typestore of ``msgtype`` alone, from its ``.msg`` text (a definition a bag carries)."""
    store = get_typestore(Stores.EMPTY)
    store.register(get_types_from_msg(msgdef, msgtype))
    return store
