"""The 1 kHz messages to and from their CDR bytes in a few microseconds, without rclpy's conversion.

A separate-process round trip (sample out, command back) spends much of its time not in DDS but in
rclpy's message conversion: ``publish(message)`` converts the Python object to a C struct and
serialises it, and a subscription builds a new Python object through the message's ``__init__``
(with a nested ``Header`` and ``Time``). On this machine a two-process ping-pong of
``ActuatorState`` / ``ValveCommand`` at 1 kHz had a round-trip median of 428-452 us with message
objects and 280 us with the same bytes packed and unpacked by :mod:`struct` (docs/performance.md).

:class:`MessageCodec` does that for any message made of numbers, booleans, strings, nested
messages, fixed arrays and sequences of numbers, from the message class's own field table:

* :meth:`MessageCodec.encode` gives the bytes ``rclpy.serialization.serialize_message`` gives
  (XCDR1 little endian, the encapsulation rmw_fastrtps writes), to be published with
  ``publisher.publish(data)``;
* :meth:`MessageCodec.decode` builds the message object from a raw subscription's bytes
  (``create_subscription(..., raw=True)``), filling its slots directly.

Padding bytes are written as zeros (rclpy leaves whatever was in memory), so the bytes equal
``serialize_message``'s except there, and except that rclpy's may be longer: Fast CDR sizes its
buffer for the largest alignment, and a message with empty sequences then carries a few
trailing bytes that no field reads. A message type with a field the codec does not know (a
sequence of messages, ``wstring``, ``char``) has no codec: :meth:`MessageCodec.for_type` returns
None and the caller keeps rclpy's way. ``HYDRAULIC_CDR=rclpy`` turns the codec off everywhere
(for comparisons). ROS-free: the message classes are only inspected (``rosidl_generator_py``'s
``get_fields_and_field_types`` and ``_<field>`` slots).
"""

from __future__ import annotations

import array
import importlib
import operator
import os
import re
import struct
from typing import Any

import numpy as np

__all__ = ['MessageCodec', 'CDR_VARIABLE', 'codec_enabled']

CDR_VARIABLE = 'HYDRAULIC_CDR'
_ENCAPSULATION = b'\x00\x01\x00\x00'   # CDR, little endian, no options (as rmw_fastrtps writes)
_HEADER_BYTES = len(_ENCAPSULATION)

# ROS IDL type -> (struct code, size, array typecode, numpy dtype)
_PRIMITIVES = {
    'boolean': ('?', 1, None, None),
    'octet': ('B', 1, None, None),
    'int8': ('b', 1, 'b', '<i1'),
    'uint8': ('B', 1, 'B', '<u1'),
    'int16': ('h', 2, 'h', '<i2'),
    'uint16': ('H', 2, 'H', '<u2'),
    'int32': ('i', 4, 'i', '<i4'),
    'uint32': ('I', 4, 'I', '<u4'),
    'int64': ('q', 8, 'q', '<i8'),
    'uint64': ('Q', 8, 'Q', '<u8'),
    'float': ('f', 4, 'f', '<f4'),
    'double': ('d', 8, 'd', '<f8'),
}
_SEQUENCE = re.compile(r'^sequence<([a-z0-9]+)(?:, *\d+)?>$')
_ARRAY = re.compile(r'^([a-z0-9]+)\[(\d+)\]$')
_STRING = re.compile(r'^string(?:<=\d+)?$')
_NESTED = re.compile(r'^([A-Za-z0-9_]+)/([A-Za-z0-9_]+)$')

_CHECK_FIELDS = os.environ.get('ROS_PYTHON_CHECK_FIELDS', '') == '1'   # as rosidl's __init__


def codec_enabled() -> bool:
    """Whether the environment lets the codec replace rclpy's conversion (``HYDRAULIC_CDR``)."""
    return os.environ.get(CDR_VARIABLE, 'fast') != 'rclpy'


class _Unsupported(Exception):
    """A field type the codec does not handle."""


def _pad(offset: int, size: int) -> int:
    return -offset % size


class _Run:
    """Consecutive fixed-size primitives: one ``struct`` call per start alignment (0-7)."""

    def __init__(self, paths: list[str], codes: list[str], sizes: list[int]) -> None:
        self.count = len(paths)
        self.get = operator.attrgetter(*paths) if len(paths) > 1 else \
            (lambda message, _g=operator.attrgetter(paths[0]): (_g(message),))
        self.structs = []
        for start in range(8):
            offset, fmt = start, '<'
            for code, size in zip(codes, sizes):
                pad = _pad(offset, size)
                fmt += 'x' * pad + code
                offset += pad + size
            self.structs.append(struct.Struct(fmt))


class MessageCodec:
    """CDR encoder and decoder of one message type (see the module's docstring).

    Parameters
    ----------
    message_type : type
        A ``rosidl_generator_py`` message class.

    Raises
    ------
    ValueError
        If a field's type is not supported (see :meth:`for_type` for the non-raising form).
    """

    _cache: dict[type, 'MessageCodec | None'] = {}

    def __init__(self, message_type: type) -> None:
        self.message_type = message_type
        self._ops: list[tuple] = []          # encode / decode steps, in wire order
        self._pending: tuple[list, list, list] = ([], [], [])
        try:
            self._plan = self._compile(message_type, '')
        except _Unsupported as unsupported:
            raise ValueError(f'{message_type.__name__}: {unsupported}') from None
        self._flush()

    @classmethod
    def for_type(cls, message_type: type) -> 'MessageCodec | None':
        """The codec of ``message_type`` (built once per process), or None if the type has a
        field the codec does not handle or the environment turned the codec off."""
        if not codec_enabled():
            return None
        if message_type not in cls._cache:
            try:
                cls._cache[message_type] = cls(message_type)
            except ValueError:
                cls._cache[message_type] = None
        return cls._cache[message_type]

    # --- compiling -----------------------------------------------------------------------
    def _flush(self) -> None:
        paths, codes, sizes = self._pending
        if paths:
            self._ops.append(('run', _Run(paths, codes, sizes)))
        self._pending = ([], [], [])

    def _compile(self, message_type: type, prefix: str) -> tuple:
        """The decode plan of ``message_type``: (class, [(slot, kind, detail)], whether it has
        a ``_check_fields`` slot); appends the
        wire steps to ``self._ops`` on the way."""
        fields = []
        for name, idl in message_type.get_fields_and_field_types().items():
            slot = '_' + name
            path = prefix + slot
            if idl in _PRIMITIVES:
                code, size, _typecode, _dtype = _PRIMITIVES[idl]
                if idl == 'octet':
                    raise _Unsupported(f'field {name!r} of type {idl}')
                self._pending[0].append(path)
                self._pending[1].append(code)
                self._pending[2].append(size)
                fields.append((slot, 'value', None))
            elif _STRING.match(idl):
                self._flush()
                self._ops.append(('string', operator.attrgetter(path)))
                fields.append((slot, 'value', None))
            elif (match := _SEQUENCE.match(idl)) or (match := _ARRAY.match(idl)):
                element = match.group(1)
                if element not in _PRIMITIVES or _PRIMITIVES[element][2] is None:
                    raise _Unsupported(f'field {name!r} of type {idl}')
                _code, size, typecode, dtype = _PRIMITIVES[element]
                self._flush()
                if match.re is _SEQUENCE:
                    self._ops.append(('sequence', operator.attrgetter(path), typecode, size))
                    fields.append((slot, 'value', None))
                else:
                    length = int(match.group(2))
                    self._ops.append(('array', operator.attrgetter(path), np.dtype(dtype),
                                      size, length))
                    fields.append((slot, 'value', None))
            elif match := _NESTED.match(idl):
                package, type_name = match.groups()
                nested = getattr(importlib.import_module(f'{package}.msg'), type_name)
                fields.append((slot, 'message', self._compile(nested, path + '.')))
            else:
                raise _Unsupported(f'field {name!r} of type {idl}')
        return (message_type, fields, '_check_fields' in getattr(message_type, '__slots__', ()))

    # --- encoding ------------------------------------------------------------------------
    def encode(self, message: Any) -> bytes:
        """The CDR bytes of ``message`` (an instance of this codec's type), encapsulation
        header included: what ``serialize_message`` gives, with zeros for padding."""
        out = bytearray(_ENCAPSULATION)
        for op in self._ops:
            kind = op[0]
            offset = len(out) - _HEADER_BYTES
            if kind == 'run':
                run = op[1]
                values = run.get(message)
                out += run.structs[offset & 7].pack(*values)
            elif kind == 'string':
                text = op[1](message).encode('utf-8')
                out += bytes(_pad(offset, 4))
                out += struct.pack('<I', len(text) + 1)
                out += text
                out += b'\x00'
            elif kind == 'sequence':
                _kind, get, typecode, size = op
                values = get(message)
                if not isinstance(values, array.array) or values.typecode != typecode:
                    values = array.array(typecode, values)
                out += bytes(_pad(offset, 4))
                out += struct.pack('<I', len(values))
                if len(values):      # Fast CDR aligns the elements only when there are some
                    out += bytes(_pad(len(out) - _HEADER_BYTES, size))
                    out += values.tobytes()
            else:   # array
                _kind, get, dtype, size, length = op
                values = np.asarray(get(message), dtype=dtype)
                if values.shape != (length,):
                    raise ValueError(f'an array field has {values.size} values, not {length}')
                out += bytes(_pad(offset, size))
                out += values.tobytes()
        return bytes(out)

    # --- decoding ------------------------------------------------------------------------
    def decode(self, data: bytes) -> Any:
        """The message object of ``data`` (CDR bytes as a raw subscription delivers them).

        Raises
        ------
        ValueError
            If ``data`` is too short, does not start with a little-endian CDR header or holds
            an invalid string.
        """
        if data[:2] != _ENCAPSULATION[:2]:
            raise ValueError('not little-endian CDR (encapsulation '
                             f'{bytes(data[:2]).hex()})')
        values: list = []
        offset = _HEADER_BYTES
        try:
            for op in self._ops:
                kind = op[0]
                position = offset - _HEADER_BYTES
                if kind == 'run':
                    unpacker = op[1].structs[position & 7]
                    values.extend(unpacker.unpack_from(data, offset))
                    offset += unpacker.size
                elif kind == 'string':
                    offset += _pad(position, 4)
                    (length,) = struct.unpack_from('<I', data, offset)
                    offset += 4
                    raw = data[offset:offset + length]
                    if length < 1 or len(raw) != length or raw[-1] != 0:
                        raise ValueError('a string is not NUL-terminated within the data')
                    values.append(bytes(raw[:-1]).decode('utf-8'))
                    offset += length
                elif kind == 'sequence':
                    _kind, _get, typecode, size = op
                    offset += _pad(position, 4)
                    (count,) = struct.unpack_from('<I', data, offset)
                    offset += 4
                    sequence = array.array(typecode)
                    if count:
                        offset += _pad(offset - _HEADER_BYTES, size)
                        end = offset + count * size
                        if end > len(data):
                            raise ValueError(f'a sequence of {count} values runs past the data')
                        sequence.frombytes(data[offset:end])
                        offset = end
                    values.append(sequence)
                else:   # array
                    _kind, _get, dtype, size, length = op
                    offset += _pad(position, size)
                    values.append(np.frombuffer(data, dtype, length, offset).copy())
                    offset += size * length
        except struct.error as error:
            raise ValueError(f'the data ends early ({len(data)} bytes): {error}') from None
        except UnicodeDecodeError as error:
            raise ValueError(f'a string is not UTF-8: {error}') from None
        return _build(self._plan, iter(values))


def _build(plan: tuple, values) -> Any:
    """A message object from its plan and the decoded leaf values, in wire order."""
    message_type, fields, has_check_fields = plan
    message = message_type.__new__(message_type)
    if has_check_fields:                  # Jazzy's rosidl: set by __init__, read by setters
        message._check_fields = _CHECK_FIELDS
    for slot, kind, detail in fields:
        setattr(message, slot, next(values) if kind == 'value' else _build(detail, values))
    return message

