"""Baseline: a raw-UDP Python ping-pong on loopback at 1 kHz - the floor for Python IPC here.

``ping`` sends a datagram the size of a serialised ``ActuatorState`` (96 bytes) at absolute
1 ms deadlines, waiting for answers with ``select`` until the next deadline; ``pong`` echoes
each datagram back from a blocking ``recvfrom``. ``ping`` writes the timestamps of
:mod:`bench.stats` (a tick takes the answer at the next tick) and sends ``pong`` a stop datagram.

    python -m bench.udp_pingpong pong --port 47000
    python -m bench.udp_pingpong ping --port 47000 --duration 60 --out udp.npz
"""

from __future__ import annotations

import select
import socket
import struct
import time

from bench.loop_cli import loop_arguments

__all__ = ['main']

_PAYLOAD_BYTES = 96
_STOP = -2           # sequence of the datagram that ends pong
_HELLO = -1          # sequence of the datagrams that wait for pong to be up


def _packet(sequence: int) -> bytes:
    return struct.pack('<q', sequence).ljust(_PAYLOAD_BYTES, b'\0')


def _ping(port: int, duration_s: float, out: str, period_s: float,
          started_file: str | None) -> int:
    from hydraulic_common.core.timing_log import StepTimingLog

    log = StepTimingLog(out, period_s)
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(('127.0.0.1', 0))
    sock.setblocking(False)
    target = ('127.0.0.1', port)
    give_up_s = time.monotonic() + 30.0
    while True:                                    # wait for pong
        sock.sendto(_packet(_HELLO), target)
        if select.select([sock], [], [], 0.1)[0]:
            try:
                if struct.unpack_from('<q', sock.recv(_PAYLOAD_BYTES))[0] == _HELLO:
                    break
            except ConnectionRefusedError:
                pass
        if time.monotonic() > give_up_s:
            print('ping: no pong within 30 s', flush=True)
            return 1
    if started_file:
        open(started_file, 'w').close()
    monotonic = time.monotonic
    start_s = log.start_s = monotonic()
    steps = int(round(duration_s / period_s))
    for sequence in range(steps):
        deadline_s = start_s + sequence * period_s
        while True:
            remaining = deadline_s - monotonic()
            if remaining <= 0.0:
                break
            if select.select([sock], [], [], remaining)[0]:
                data = sock.recv(_PAYLOAD_BYTES)
                log.command_s.append(monotonic())
                log.command_sequence.append(struct.unpack_from('<q', data)[0])
        now = monotonic()
        if sequence > 0:
            log.step_s.append(now)
            log.step_index.append(sequence - 1)
        log.publish_s.append(now)
        log.publish_sequence.append(sequence)
        sock.sendto(_packet(sequence), target)
    sock.sendto(_packet(_STOP), target)
    log.save()
    return 0


def _pong(port: int) -> int:
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(('127.0.0.1', port))
    while True:
        data, source = sock.recvfrom(_PAYLOAD_BYTES)
        if struct.unpack_from('<q', data)[0] == _STOP:
            return 0
        sock.sendto(data, source)


def free_udp_port() -> int:
    """A loopback UDP port nobody uses right now."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        sock.bind(('127.0.0.1', 0))
        return sock.getsockname()[1]


def main(argv: list[str] | None = None) -> int:
    args = loop_arguments(__doc__, argv, roles=('ping', 'pong'), port=True)
    if args.role == 'ping':
        return _ping(args.port, args.duration, args.out, 1.0 / args.rate,
                     args.started_file)
    return _pong(args.port)


if __name__ == '__main__':
    raise SystemExit(main())
