"""Run inside a network namespace: count the frames on one interface (raw AF_PACKET socket,
both directions) until SIGTERM/SIGINT, then print one JSON line of counts.

Prints ``ready`` once the socket is bound (the test starts the ROS processes only then).
Usage: ``python netns_capture.py INTERFACE``. Needs root (CAP_NET_RAW).
"""

from __future__ import annotations

import json
import signal
import socket
import sys

ETH_P_ALL = 0x0003
RTPS_MAGIC = b'RTPS'


def _udp_payload(frame: bytes) -> bytes | None:
    """The UDP payload of an Ethernet frame carrying IPv4 or IPv6 UDP, else None."""
    if len(frame) < 14:
        return None
    ethertype = int.from_bytes(frame[12:14], 'big')
    if ethertype == 0x0800 and len(frame) >= 34:
        header = (frame[14] & 0x0F) * 4
        if frame[23] == 17:
            return frame[14 + header + 8:]
    elif ethertype == 0x86DD and len(frame) >= 62 and frame[20] == 17:
        return frame[14 + 40 + 8:]
    return None


def main() -> int:
    interface = sys.argv[1]
    capture = socket.socket(socket.AF_PACKET, socket.SOCK_RAW, socket.ntohs(ETH_P_ALL))
    capture.bind((interface, 0))
    capture.settimeout(0.1)
    stop = [False]
    for sig in (signal.SIGTERM, signal.SIGINT):
        signal.signal(sig, lambda *_: stop.__setitem__(0, True))
    counts = {'frames': 0, 'udp': 0, 'rtps': 0, 'examples': []}
    print('ready', flush=True)
    while not stop[0]:
        try:
            frame, _address = capture.recvfrom(65535)
        except (socket.timeout, InterruptedError):
            continue
        counts['frames'] += 1
        payload = _udp_payload(frame)
        if payload is None:
            continue
        counts['udp'] += 1
        if payload[:4] == RTPS_MAGIC:
            counts['rtps'] += 1
        if len(counts['examples']) < 5:
            counts['examples'].append(frame[:64].hex())
    print(json.dumps(counts), flush=True)
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
