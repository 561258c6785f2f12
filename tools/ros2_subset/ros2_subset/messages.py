"""Messages <-> YAML as rosidl_runtime_py does it (not on PyPI): what echo, pub and call need.

``message_to_yaml`` gives ``ros2 topic echo``'s layout: fields in ``.msg`` order, block style,
sequences and strings longer than ``truncate_length`` cut with a ``'...'`` entry;
``message_to_csv`` its ``--csv`` line (every field, nested ones flattened, comma-separated).
``set_message_fields`` fills a message or request from the YAML dict that ``ros2 topic pub`` and
``ros2 service call`` take.
"""

import array
import importlib
import sys
from collections import OrderedDict
from functools import partial

__all__ = ['message_to_csv', 'message_to_ordereddict', 'message_to_yaml', 'set_message_fields',
           'check_message_fields']

DEFAULT_TRUNCATE_LENGTH = 128


def _abbreviated_array(value, field_type) -> str:
    import rosidl_parser.definition as definition

    def type_name(value_type):
        if isinstance(value_type, definition.BasicType):
            return value_type.typename
        if isinstance(value_type, definition.AbstractString):
            return 'string'
        if isinstance(value_type, definition.AbstractWString):
            return 'wstring'
        if isinstance(value_type, definition.NamespacedType):
            return '/'.join(value_type.namespaced_name())
        return 'unknown'

    name = type_name(field_type.value_type)
    if isinstance(field_type, definition.Array):
        return f'<array type: {name}[{field_type.size}]>'
    if isinstance(field_type, definition.BoundedSequence):
        return f'<sequence type: {name}[{field_type.maximum_size}], length: {len(value)}>'
    if isinstance(field_type, definition.UnboundedSequence):
        return f'<sequence type: {name}, length: {len(value)}>'
    return 'unknown'


def _convert(value, field_type=None, truncate_length=None, no_arr=False, no_str=False):
    import numpy

    options = {'truncate_length': truncate_length, 'no_arr': no_arr, 'no_str': no_str}
    if isinstance(value, bytes):
        text = ''.join(chr(c) for c in value[:truncate_length])
        return text + '...' if truncate_length is not None and len(value) > truncate_length \
            else text
    if isinstance(value, str):
        if no_str:
            return f'<string length: <{len(value)}>>'
        if truncate_length is not None and len(value) > truncate_length:
            return value[:truncate_length] + '...'
        return value
    if isinstance(value, (list, tuple, array.array, numpy.ndarray)):
        if no_arr and field_type is not None:
            return _abbreviated_array(value, field_type)
        kind = tuple if isinstance(value, tuple) else list
        items = [_convert(v, **options) for v in value[:truncate_length]]
        if truncate_length is not None and len(value) > truncate_length:
            items.append('...')
        return kind(items)
    if isinstance(value, numpy.number):
        return value.item()
    if isinstance(value, (bool, float, int)):
        return value
    return message_to_ordereddict(value, **options)


def message_to_ordereddict(message, truncate_length=None, no_arr=False, no_str=False):
    fields = message.get_fields_and_field_types().keys()
    return OrderedDict(
        (name, _convert(getattr(message, name, None), field_type, truncate_length, no_arr,
                        no_str))
        for name, field_type in zip(fields, message.SLOT_TYPES))


def _csv_value(value, field_type=None, truncate_length=None, no_arr=False, no_str=False) -> str:
    import numpy

    options = {'truncate_length': truncate_length, 'no_arr': no_arr, 'no_str': no_str}
    if isinstance(value, (list, tuple, array.array, numpy.ndarray)):
        if no_arr and field_type is not None:
            return _abbreviated_array(value, field_type)
        cells = []
        for index, item in enumerate(value):
            if truncate_length is not None and index >= truncate_length:
                cells.append('...')
                break
            cells.append(_csv_value(item, **options))
        return ','.join(cells)
    if isinstance(value, (bool, bytes, float, int, str, numpy.number)):
        if no_str and isinstance(value, str):
            value = f'<string length: <{len(value)}>>'
        elif isinstance(value, (bytes, str)) and truncate_length is not None \
                and len(value) > truncate_length:
            value = value[:truncate_length] + (b'...' if isinstance(value, bytes) else '...')
        return str(value)
    return message_to_csv(value, **options)


def message_to_csv(message, truncate_length=None, no_arr=False, no_str=False) -> str:
    """``ros2 topic echo --csv``'s line for ``message``: every field in ``.msg`` order, nested
    messages and arrays flattened, as rosidl_runtime_py's ``message_to_csv`` writes it."""
    return ','.join(
        _csv_value(getattr(message, name), field_type, truncate_length, no_arr, no_str)
        for name, field_type in zip(message.get_fields_and_field_types(), message.SLOT_TYPES))


def _represent_ordereddict(dumper, data):
    return dumper.represent_mapping('tag:yaml.org,2002:map', data.items())


def message_to_yaml(message, truncate_length=None, no_arr=False, no_str=False,
                    flow_style=False) -> str:
    import yaml

    yaml.add_representer(OrderedDict, _represent_ordereddict)
    return yaml.dump(message_to_ordereddict(message, truncate_length, no_arr, no_str),
                     allow_unicode=True, width=sys.maxsize, default_flow_style=flow_style)


def _message_class(namespaced_type):
    module = importlib.import_module('.'.join(namespaced_type.namespaces))
    return getattr(module, namespaced_type.name)


def set_message_fields(message, values, expand_header_auto: bool = False,
                       expand_time_now: bool = False) -> list:
    """Fill ``message`` from a dict, as rosidl_runtime_py's ``set_message_fields`` (Jazzy).

    Field name: value, a dict for a nested message, a list of dicts for a sequence of
    messages. Each value goes through the field's own type (``float('1')``, ``int(2.7)``:
    the same conversions, and so the same errors, as the real one). With
    ``expand_header_auto`` a ``std_msgs/Header`` given as ``auto`` and with
    ``expand_time_now`` a ``builtin_interfaces/Time`` given as ``now`` are left for the
    caller: the setters returned take the time to put there (``ros2 topic pub`` calls them with
    its clock's time before each publish). Raises AttributeError for an unknown field,
    TypeError or ValueError for a value its field cannot take.
    """
    import numpy
    from rosidl_parser.definition import AbstractNestedType, NamespacedType

    timestamp_fields: list = []

    def fill(message, values) -> None:
        try:
            items = values.items()
        except AttributeError:
            raise TypeError(f"Value '{values}' is expected to be a dictionary but is a "
                            f'{type(values).__name__}') from None
        for field_name, field_value in items:
            field = getattr(message, field_name)
            field_type = type(field)
            qualified_name = f'{field_type.__module__}.{field_type.__name__}'
            if field_type is array.array:
                value = field_type(field.typecode, field_value)
            elif field_type is numpy.ndarray:
                value = numpy.array(field_value, dtype=field.dtype)
            elif type(field_value) is field_type:
                value = field_value
            elif qualified_name == 'std_msgs.msg._header.Header' and field_value == 'auto' \
                    and expand_header_auto:
                timestamp_fields.append(partial(setattr, field, 'stamp'))
                continue
            elif qualified_name == 'builtin_interfaces.msg._time.Time' \
                    and field_value == 'now' and expand_time_now:
                timestamp_fields.append(partial(setattr, message, field_name))
                continue
            else:
                try:
                    value = field_type(field_value)
                except TypeError:
                    value = field_type()
                    fill(value, field_value)
            slot_types = dict(zip(message.get_fields_and_field_types().keys(),
                                  message.SLOT_TYPES))
            rosidl_type = slot_types[field_name]
            if isinstance(rosidl_type, AbstractNestedType) \
                    and isinstance(rosidl_type.value_type, NamespacedType):
                item_class = _message_class(rosidl_type.value_type)
                for index in range(len(value)):
                    item = item_class()
                    fill(item, value[index])
                    value[index] = item
            setattr(message, field_name, value)

    fill(message, values)
    return timestamp_fields


def check_message_fields(message) -> None:
    """Raise AssertionError (the message classes' own text) if a field of ``message`` holds a
    value its type cannot carry: ``-1`` in a uint8, ``2**40`` in an int32.

    The generated classes check this on assignment only under ROS_PYTHON_CHECK_FIELDS=1
    (always before Jazzy); without it such a value would reach the C conversion at publish
    time, which wraps it silently or fails with a traceback. Each message is copied into one
    made with ``check_fields=True``, so the checks run whatever the environment says.
    """
    from rosidl_parser.definition import AbstractNestedType, NamespacedType

    checked = type(message)(check_fields=True)
    for (name, _), slot_type in zip(message.get_fields_and_field_types().items(),
                                    message.SLOT_TYPES):
        value = getattr(message, name)
        if isinstance(slot_type, NamespacedType):
            check_message_fields(value)
        elif isinstance(slot_type, AbstractNestedType) \
                and isinstance(slot_type.value_type, NamespacedType):
            for item in value:
                check_message_fields(item)
        setattr(checked, name, value)
