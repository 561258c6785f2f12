"""The loop's critical writes and reads as CDR bytes: :mod:`hydraulic_common.core.cdr` under rclpy.

The plant's sample and the controller's command cross a process boundary at every step. Packed
by :class:`~hydraulic_common.core.cdr.MessageCodec` instead of rclpy's conversion, a two-process
round trip is about 150 us shorter at the median on this machine (docs/performance.md). The
topics, types and QoS stay what they were: any ROS tool or node on the other side sees the same
messages.

* :func:`stream_writer` - ``publish(message)`` for a publisher, through the codec;
* :func:`create_stream_subscription` - a raw subscription whose callback gets the decoded
  message. Data the codec cannot decode (another middleware's encapsulation) goes through
  rclpy's ``deserialize_message``; data that neither decodes is dropped and counted
  (``dropped``), with a warning at most once a second: a malformed message never reaches a
  callback, as with rclpy's own subscriptions.

A type is used through the codec only if, at start-up, the codec's bytes of a default message
and this process's middleware's read back to it both ways (and ours are not longer); otherwise
rclpy's way is kept. ``HYDRAULIC_CDR=rclpy`` keeps rclpy's way everywhere.
"""

from __future__ import annotations

from typing import Any, Callable

from rclpy.node import Node
from rclpy.serialization import deserialize_message, serialize_message

from hydraulic_common.core.cdr import MessageCodec
from hydraulic_common.core.log_throttle import LogThrottle

__all__ = ['checked_codec', 'stream_writer', 'create_stream_subscription', 'DecodingCallback']

_checked: dict[type, MessageCodec | None] = {}


def checked_codec(message_type: type) -> MessageCodec | None:
    """The codec of ``message_type`` if it exists and agrees with this process's middleware on a
    default message; None otherwise (use rclpy's conversion). Checked once per type."""
    if message_type not in _checked:
        codec = MessageCodec.for_type(message_type)
        if codec is not None:
            probe = message_type()
            ours = codec.encode(probe)
            theirs = serialize_message(probe)
            if (len(ours) > len(theirs) or deserialize_message(ours, message_type) != probe
                    or codec.decode(theirs) != probe):
                codec = None
        _checked[message_type] = codec
    return _checked[message_type]


def stream_writer(publisher) -> Callable[[Any], None]:
    """``publish(message)`` for ``publisher``: the codec's bytes if its type has a checked
    codec, else the message itself."""
    codec = checked_codec(publisher.msg_type)
    if codec is None:
        return publisher.publish
    encode = codec.encode
    return lambda message: publisher.publish(encode(message))


class DecodingCallback:
    """A raw subscription's callback: decode, then call ``callback`` with the message."""

    def __init__(self, codec: MessageCodec, callback: Callable[[Any], None], logger) -> None:
        self._decode = codec.decode
        self._type = codec.message_type
        self._callback = callback
        self._logger = logger
        self._log = LogThrottle(1.0)
        #: messages dropped because they could not be decoded
        self.dropped = 0

    def __call__(self, data: bytes) -> None:
        try:
            message = self._decode(data)
        except ValueError as error:
            try:
                message = deserialize_message(data, self._type)
            except Exception:                       # noqa: BLE001 - any failure drops it
                self.dropped += 1
                if self._log.due():
                    self._logger.warn(f'dropped an undecodable {self._type.__name__} '
                                      f'({len(data)} bytes: {error}); {self.dropped} so far')
                return
        self._callback(message)


def create_stream_subscription(node: Node, message_type: type, topic: str,
                               callback: Callable[[Any], None], qos, **kwargs):
    """``node.create_subscription`` for a 1 kHz stream, decoded by the codec when the type has
    a checked one (the subscription is then raw; its ``callback`` is a
    :class:`DecodingCallback`); keyword arguments as ``create_subscription``'s."""
    codec = checked_codec(message_type)
    if codec is None:
        return node.create_subscription(message_type, topic, callback, qos, **kwargs)
    return node.create_subscription(
        message_type, topic, DecodingCallback(codec, callback, node.get_logger()), qos,
        raw=True, **kwargs)
