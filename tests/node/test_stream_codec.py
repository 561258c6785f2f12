"""Our CDR codec against rclpy's serialisation, and the raw stream subscriptions built on it.

The codec (``hydraulic_common.core.cdr``) replaces rclpy's conversion on the loop's critical
path, so what it writes must be what rclpy (the middleware) reads, and what it reads what the
middleware writes, for every message type we stream, with any field values.
"""

from __future__ import annotations

import array
import math
import struct
import time

import numpy as np
import pytest
import rclpy
from hypothesis import given, settings
from hypothesis import strategies as st
from rclpy.serialization import deserialize_message, serialize_message

from hydraulic_common.core.cdr import CDR_VARIABLE, MessageCodec
from hydraulic_common.stream_codec import (DecodingCallback, checked_codec,
                                           create_stream_subscription, stream_writer)
from hydraulic_interfaces import msg as hydraulic_msg
from std_msgs.msg import Float64, Header

# Every message of ours; all of them are made of fields the codec handles.
OUR_TYPES = [getattr(hydraulic_msg, name) for name in sorted(dir(hydraulic_msg))
             if isinstance(getattr(hydraulic_msg, name), type)
             and hasattr(getattr(hydraulic_msg, name), 'get_fields_and_field_types')]

_INTS = {'int8': (-2**7, 2**7 - 1), 'uint8': (0, 2**8 - 1), 'int16': (-2**15, 2**15 - 1),
         'uint16': (0, 2**16 - 1), 'int32': (-2**31, 2**31 - 1), 'uint32': (0, 2**32 - 1),
         'int64': (-2**63, 2**63 - 1), 'uint64': (0, 2**64 - 1)}
_DTYPES = {'int8': np.int8, 'uint8': np.uint8, 'int16': np.int16, 'uint16': np.uint16,
           'int32': np.int32, 'uint32': np.uint32, 'int64': np.int64, 'uint64': np.uint64,
           'float': np.float32, 'double': np.float64}
_FLOATS = st.floats(allow_nan=False, width=64)
_FLOATS32 = st.floats(allow_nan=False, width=32)
# A ROS string cannot hold NUL: rclpy's C conversion ends it there.
_TEXT = st.text(st.characters(blacklist_categories=('Cs',), blacklist_characters='\x00'),
                max_size=12)


def _element(idl: str):
    if idl in _INTS:
        return st.integers(*_INTS[idl])
    if idl == 'double':
        return _FLOATS
    if idl == 'float':
        return _FLOATS32
    if idl == 'boolean':
        return st.booleans()
    raise AssertionError(idl)


@st.composite
def _message(draw, message_type):
    """A message of ``message_type`` with every field drawn (strings, arrays, sequences)."""
    message = message_type()
    for name, idl in message_type.get_fields_and_field_types().items():
        if idl.startswith('sequence<'):
            element = idl[len('sequence<'):-1].split(',')[0]
            value = draw(st.lists(_element(element), max_size=5))
        elif idl.endswith(']'):
            element, length = idl[:-1].split('[')
            value = np.array(draw(st.lists(_element(element), min_size=int(length),
                                           max_size=int(length))), dtype=_DTYPES[element])
        elif idl.startswith('string'):
            value = draw(_TEXT)
        elif '/' in idl:
            package, type_name = idl.split('/')
            module = __import__(f'{package}.msg', fromlist=[type_name])
            value = draw(_message(getattr(module, type_name)))
        else:
            value = draw(_element(idl))
        setattr(message, name, value)
    return message


def test_every_message_of_ours_has_a_codec_and_unsupported_fields_have_none():
    assert len(OUR_TYPES) >= 12
    for message_type in OUR_TYPES:
        assert MessageCodec.for_type(message_type) is not None, message_type.__name__
        assert checked_codec(message_type) is not None, message_type.__name__
    from diagnostic_msgs.msg import DiagnosticArray
    from sensor_msgs.msg import JointState
    # A sequence of messages, a sequence of strings: rclpy's way.
    assert MessageCodec.for_type(DiagnosticArray) is None
    assert MessageCodec.for_type(JointState) is None
    with pytest.raises(ValueError, match='JointState: field .name. of type sequence<string>'):
        MessageCodec(JointState)


def test_the_environment_turns_the_codec_off(monkeypatch):
    monkeypatch.setenv(CDR_VARIABLE, 'rclpy')
    assert MessageCodec.for_type(hydraulic_msg.ValveCommand) is None


@pytest.mark.parametrize('message_type', OUR_TYPES, ids=lambda t: t.__name__)
def test_the_codec_and_rclpy_read_each_others_bytes(message_type):
    codec = MessageCodec(message_type)

    @settings(max_examples=60, deadline=None)
    @given(_message(message_type))
    def check(message):
        ours, theirs = codec.encode(message), serialize_message(message)
        assert deserialize_message(ours, message_type) == message
        decoded = codec.decode(theirs)
        assert decoded == message and type(decoded) is message_type
        # The bytes are rclpy's but for padding, which ours leaves at zero, and rclpy's
        # trailing bytes (its buffer is sized for the largest alignment of empty sequences).
        assert len(ours) <= len(theirs)
        assert all(a == b or a == 0 for a, b in zip(ours, theirs))
        if not any(len(value) == 0 for name in message_type.get_fields_and_field_types()
                   if isinstance(value := getattr(message, name), array.array)):
            assert len(ours) == len(theirs)

    check()


def test_a_decoded_message_behaves_as_one_built_by_rclpy():
    message = hydraulic_msg.ValveCommand(sensor_sequence=7, unit=1, current=[0.5, -0.25])
    message.header.frame_id = 'valves'
    decoded = MessageCodec(hydraulic_msg.ValveCommand).decode(serialize_message(message))
    assert decoded == message and repr(decoded) == repr(message)
    decoded.current = [1.0]                 # its setters work (rosidl's _check_fields is set)
    decoded.header.stamp.sec = 3
    assert list(decoded.current) == [1.0] and decoded.header.stamp.sec == 3
    sensors = MessageCodec(hydraulic_msg.StewartSensors).decode(
        serialize_message(hydraulic_msg.StewartSensors(leg_length=np.arange(6.0))))
    assert sensors.leg_length.dtype == np.float64 and sensors.leg_length.flags.writeable
    assert list(sensors.leg_length) == [0.0, 1.0, 2.0, 3.0, 4.0, 5.0]


def test_malformed_data_is_a_value_error_never_a_message():
    codec = MessageCodec(hydraulic_msg.ValveCommand)
    good = codec.encode(hydraulic_msg.ValveCommand(current=[1.0, 2.0]))
    with pytest.raises(ValueError, match='runs past the data'):
        codec.decode(good[:-3])
    state = MessageCodec(hydraulic_msg.ActuatorState)
    with pytest.raises(ValueError, match='ends early'):
        state.decode(state.encode(hydraulic_msg.ActuatorState())[:-1])
    with pytest.raises(ValueError, match='little-endian'):
        codec.decode(b'\x00\x00' + good[2:])
    # The frame_id length says 1000 bytes, the data has 50.
    with pytest.raises(ValueError, match='NUL-terminated'):
        codec.decode(good[:12] + struct.pack('<I', 1000) + good[16:])
    # A sequence that claims 2**31 values.
    count_at = len(good) - 2 * 8 - 4
    with pytest.raises(ValueError, match='runs past the data'):
        codec.decode(good[:count_at] + struct.pack('<I', 2**31) + good[count_at + 4:])
    with pytest.raises(ValueError, match='UTF-8'):
        codec.decode(MessageCodec(Header).encode(Header(frame_id='ab')).replace(b'ab', b'\xff\xfe'))
    short = hydraulic_msg.StewartSensors()
    short._leg_length = np.zeros(5)          # past the setter, which would refuse it
    with pytest.raises(ValueError, match='array field has 5 values'):
        MessageCodec(hydraulic_msg.StewartSensors).encode(short)


def test_the_callback_falls_back_to_rclpy_and_drops_what_nothing_decodes():
    taken, warnings = [], []
    logger = type('Logger', (), {'warn': lambda self, text: warnings.append(text)})()
    callback = DecodingCallback(MessageCodec(Float64), taken.append, logger)
    callback(MessageCodec(Float64).encode(Float64(data=2.5)))
    callback(b'\x00\x00\x00\x00' + struct.pack('>d', 1.5))    # big endian: rclpy reads it
    callback(b'\x00\x01\x00\x00\x05')                         # nothing reads it
    callback(b'')
    assert [message.data for message in taken] == [2.5, 1.5]
    assert callback.dropped == 2
    assert len(warnings) == 1 and 'dropped an undecodable Float64 (5 bytes' in warnings[0]


def test_a_raw_stream_subscription_gets_messages_and_survives_garbage():
    rclpy.init()
    try:
        node = rclpy.create_node('stream_codec_test')
        taken = []
        subscription = create_stream_subscription(node, hydraulic_msg.ValveCommand,
                                                  'codec_test', taken.append, 10)
        assert subscription.raw and isinstance(subscription.callback, DecodingCallback)
        publisher = node.create_publisher(hydraulic_msg.ValveCommand, 'codec_test', 10)
        write = stream_writer(publisher)
        write(hydraulic_msg.ValveCommand(sensor_sequence=1, current=[0.5]))
        publisher.publish(b'\x00\x01\x00\x00garbage')
        publisher.publish(hydraulic_msg.ValveCommand(sensor_sequence=2, current=[-0.5]))
        deadline = time.monotonic() + 10.0
        while len(taken) < 2 and time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.05)
        assert [(m.sensor_sequence, list(m.current)) for m in taken] == [(1, [0.5]), (2, [-0.5])]
        assert subscription.callback.dropped == 1
        assert all(math.isfinite(value) for m in taken for value in m.current)
        node.destroy_node()
    finally:
        rclpy.shutdown()
