"""What a publisher put on the wire, as a message: tests that replace ``publisher.publish``.

The loop's critical writers publish CDR bytes (``hydraulic_common.stream_codec``), other
publishers message objects; a replaced ``publish`` gets either. Bytes are read back by rclpy's
own deserialisation, not by our codec, so such a test checks what any reader would see.
"""

from __future__ import annotations

from rclpy.serialization import deserialize_message

from hydraulic_interfaces.msg import ValveCommand

__all__ = ['as_message', 'as_command']


def as_message(data, message_type):
    """``data`` (a message object or its serialised bytes) as a ``message_type`` object."""
    if isinstance(data, message_type):
        return data
    assert isinstance(data, bytes), f'published neither {message_type.__name__} nor bytes: {data!r}'
    return deserialize_message(data, message_type)


def as_command(data) -> ValveCommand:
    """A published valve command (object or bytes) as a ``ValveCommand``."""
    return as_message(data, ValveCommand)
