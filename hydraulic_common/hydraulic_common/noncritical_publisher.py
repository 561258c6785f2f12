"""A publisher for what the 1 kHz loop reports but does not depend on: it drops, never blocks.

The critical path of a loop is the sensor sample out (plant) and the valve command out
(controller). Everything else a loop node publishes - a controller's ``~/status``, its
``~/design``, ``plant_status``, ``/diagnostics``, the standard-message mirrors (``joint_states``,
``wrench``) - goes through :class:`NonCriticalPublisher`, in the spirit of realtime_tools'
``RealtimePublisher``: the loop hands the message over and returns; a writer thread of the
node's own does the DDS write; if the writer falls behind, the oldest waiting message is
dropped and counted (``dropped``), the loop never waits for it.

Why the write goes through ``ctypes``: rclpy's ``Publisher.publish`` keeps the GIL for the whole
DDS write (``rclpy/src/rclpy/publisher.cpp``: no ``gil_scoped_release``), so in a thread of its
own a write that blocks inside the middleware would still freeze the loop's thread. The loop
therefore serialises the message (``serialize_message``: the part that needs Python, a few us)
and the writer thread hands the bytes to ``rcl_publish_serialized_message`` through ``ctypes``,
which releases the GIL for the call. What a thread cannot remove: Fast DDS sends under a
participant-wide lock, so a write stuck *inside* the transport would still delay the loop's
own next write - which is why the transport is the loopback-UDP profile
(:mod:`hydraulic_common.core.dds_transport`), where no send waits on another process.

Modes (``mode``):

* ``'thread'`` (realtime default): as above;
* ``'inline'``: ``publish`` in the caller's thread, nothing dropped - for lockstep runs, whose
  recordings must not depend on the machine's load, and for the A/B in docs/performance.md.
  ``HYDRAULIC_NONCRITICAL_MODE=inline`` forces it for every node of a process.

If ``librcl`` cannot be loaded through ``ctypes`` the thread falls back to ``publish_raw``
(GIL held during the write) and says so once.
"""

from __future__ import annotations

import collections
import ctypes
import ctypes.util
import os
import threading
import time
from typing import Any

from rclpy.duration import Duration
from rclpy.serialization import serialize_message

__all__ = ['NonCriticalPublisher', 'MODE_VARIABLE', 'QUEUE_DEPTH']

MODE_VARIABLE = 'HYDRAULIC_NONCRITICAL_MODE'
QUEUE_DEPTH = 200        # messages waiting for the writer (0.2 s of a 1 kHz stream)


class _Uint8Array(ctypes.Structure):      # rcutils_uint8_array_t = rcl_serialized_message_t
    _fields_ = [('buffer', ctypes.c_void_p), ('buffer_length', ctypes.c_size_t),
                ('buffer_capacity', ctypes.c_size_t),
                # rcutils_allocator_t: allocate, deallocate, reallocate, zero_allocate, state
                ('allocator', ctypes.c_void_p * 5)]


_rcl_publish_serialized = None
_rcl_loaded = False


def _rcl_function():
    """``rcl_publish_serialized_message`` through ctypes (the GIL released while it runs), or
    None if librcl cannot be found."""
    global _rcl_publish_serialized, _rcl_loaded
    if _rcl_loaded:
        return _rcl_publish_serialized
    _rcl_loaded = True
    path = None
    try:   # the librcl rclpy loaded: same library, same symbols
        with open('/proc/self/maps') as f:
            path = next((line.split()[-1] for line in f
                         if line.rstrip().endswith(('/librcl.so',))), None)
    except OSError:
        pass
    path = path or ctypes.util.find_library('rcl')
    if path is None:
        return None
    try:
        function = ctypes.CDLL(path).rcl_publish_serialized_message
    except (OSError, AttributeError):
        return None
    function.argtypes = [ctypes.c_void_p, ctypes.POINTER(_Uint8Array), ctypes.c_void_p]
    function.restype = ctypes.c_int
    _rcl_publish_serialized = function
    return function


class NonCriticalPublisher:
    """Publish ``message_type`` on ``topic`` off the loop's critical path (module docstring).

    ``publish(message)`` serialises ``message`` at once (the caller may reuse it) and returns;
    ``dropped`` counts the messages given up because the writer was ``QUEUE_DEPTH`` behind,
    ``failed`` the writes the middleware refused. ``close()`` stops the writer (the node's
    shutdown calls it; it is safe to call twice).
    """

    def __init__(self, node, message_type: type, topic: str, qos, mode: str | None = None,
                 queue_depth: int = QUEUE_DEPTH) -> None:
        mode = os.environ.get(MODE_VARIABLE) or mode or 'thread'
        if mode not in ('thread', 'inline'):
            raise ValueError(f'NonCriticalPublisher mode {mode!r}: use thread or inline')
        self.mode = mode
        self.publisher = node.create_publisher(message_type, topic, qos)
        self.topic_name = self.publisher.topic_name
        self.dropped = 0
        self.failed = 0
        self.published = 0
        self._logger = node.get_logger()
        self._queue: collections.deque = collections.deque()
        self._depth = queue_depth
        self._wake = threading.Event()
        self._closed = False
        self._writing = False
        self._thread = None
        if mode == 'thread':
            self._write = _rcl_function()
            if self._write is None:
                self._logger.warn('librcl not loadable through ctypes: non-critical messages '
                                  'are written with the GIL held')
            self._thread = threading.Thread(target=self._run, daemon=True,
                                            name=f'noncritical {self.topic_name}')
            self._thread.start()

    def get_subscription_count(self) -> int:
        return self.publisher.get_subscription_count()

    def publish(self, message: Any) -> None:
        """Hand ``message`` over (thread mode) or publish it now (inline); never blocks on the
        middleware in thread mode."""
        if self._thread is None:
            self.publisher.publish(message)
            self.published += 1
            return
        if self._closed:
            self.dropped += 1
            return
        queue = self._queue
        if len(queue) >= self._depth:
            try:
                queue.popleft()            # the oldest: the newest state is worth more
                self.dropped += 1
            except IndexError:             # the writer took it meanwhile
                pass
        queue.append(serialize_message(message))
        self._wake.set()

    def _run(self) -> None:
        queue, wake = self._queue, self._wake
        while True:
            wake.wait()
            wake.clear()
            while queue:
                self._writing = True
                data = queue.popleft()
                alive = self._write_one(data)
                self._writing = False
                if not alive:
                    return
            if self._closed:
                return

    def _write_one(self, data: bytes) -> bool:
        """One DDS write of ``data``; False once the publisher is gone (stop the writer)."""
        handle = self.publisher.handle
        try:
            with handle:                   # rclpy defers destroying it while we write
                if self._write is None:
                    handle.publish_raw(data)
                    ok = True
                else:
                    buffer = ctypes.create_string_buffer(data, len(data))
                    message = _Uint8Array(ctypes.cast(buffer, ctypes.c_void_p), len(data),
                                          len(data))
                    ok = self._write(handle.pointer, ctypes.byref(message), None) == 0
        except Exception:                  # destroyed (InvalidHandle) or the context shut down
            return False
        if ok:
            self.published += 1
        else:
            self.failed += 1
        return True

    def wait_for_all_acked(self, timeout) -> bool:
        """What was handed over is written, then acknowledged by every reader (``timeout``: an
        rclpy ``Duration``, shared by both waits) - as ``Publisher.wait_for_all_acked``."""
        deadline = time.monotonic() + timeout.nanoseconds * 1e-9
        while ((self._queue or self._writing) and self._thread is not None
               and self._thread.is_alive()):
            if time.monotonic() >= deadline:
                return False
            time.sleep(0.001)
        remaining_s = max(0.0, deadline - time.monotonic())
        return self.publisher.wait_for_all_acked(Duration(seconds=remaining_s))

    def close(self, timeout_s: float = 1.0) -> None:
        """Write what is waiting (up to ``timeout_s``), then stop the writer thread."""
        self._closed = True
        if self._thread is not None:
            self._wake.set()
            self._thread.join(timeout_s)
