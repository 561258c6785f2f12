"""``ros2 bag info BAG`` in rosbag2's layout, read with the rosbags library; ``ros2 bag play``
is in :mod:`ros2_subset.bag_play`.

Like rosbag2 the figures come from the bag's ``metadata.yaml`` (a bare ``.mcap``/``.db3``
file is opened instead), and the size is that of the files in the bag directory.
"""

import argparse
import os
import time
from pathlib import Path
from typing import NamedTuple

__all__ = ['VERBS', 'BagInfo', 'add_arguments', 'read_info', 'format_info', 'format_size']

VERBS = {'info': 'Print information about a bag to the screen',
         'play': 'Play back ROS data from a bag',
         'record': 'Record ROS data to a bag'}

INDENT = 19          # rosbag2: the longest label ("Topic information: ") plus one space


def add_arguments(parser: argparse.ArgumentParser) -> None:
    verbs = parser.add_subparsers(title='Commands', metavar='')
    sub = verbs.add_parser('info', help=VERBS['info'], description=VERBS['info'])
    sub.add_argument('bag_path', help='Bag to open')
    sub.add_argument('-s', '--storage', default='',
                     help='Storage implementation of bag (accepted; found from the bag)')
    sub.add_argument('-t', '--topic-name', action='store_true',
                     help='Only display topic names.')
    sub.set_defaults(main=info_main)
    from ros2_subset.bag_play import add_play_arguments, play_main

    play = verbs.add_parser('play', help=VERBS['play'], description=VERBS['play'])
    add_play_arguments(play)
    play.set_defaults(main=play_main)
    from ros2_subset.bag_record import add_record_arguments, record_main

    record = verbs.add_parser('record', help=VERBS['record'], description=VERBS['record'])
    add_record_arguments(record)
    record.set_defaults(main=record_main)


def format_size(size_bytes: int) -> str:
    """``1.6 MiB`` as rosbag2 rounds it (bytes without decimals)."""
    size, index = float(size_bytes), 0
    units = ['B', 'KiB', 'MiB', 'GiB', 'TiB']
    while size >= 1024 and index < 4:
        size /= 1024
        index += 1
    return f'{size:.{0 if index == 0 else 1}f} {units[index]}'


def _time_point(stamp_ns: int) -> str:
    seconds, nanoseconds = divmod(stamp_ns, 1_000_000_000)
    local = time.localtime(seconds)
    return (f'{time.strftime("%b %e %Y", local)} {time.strftime("%H:%M:%S", local)}.'
            f'{nanoseconds:09d} ({seconds}.{nanoseconds:09d})')


def _is_service_event(topic: str, msgtype: str) -> bool:
    return '/srv/' in msgtype and msgtype.endswith('_Event') \
        and topic.endswith('/_service_event')


class BagInfo(NamedTuple):
    """What ``ros2 bag info`` shows of one bag."""

    files: list[str]
    size_bytes: int
    storage_id: str
    ros_distro: str
    duration_ns: int
    start_ns: int
    message_count: int
    topics: list[tuple[str, str, int, str]]     # name, type, count, serialization format


def read_info(path: Path) -> BagInfo:
    """Read the bag at ``path`` (a rosbag2 directory, or a bare .mcap/.db3 file)."""
    from rosbags.rosbag2 import Reader

    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f'Bag path {path} does not exist.')
    with Reader(path) as reader:
        count = reader.message_count
        # rosbags reports an end-exclusive span (one ns longer) where rosbag2 prints the
        # metadata's duration.
        duration_ns = reader.duration - 1 if count else 0
        start_ns = reader.start_time if count else 0
        topics = [(c.topic, c.msgtype, c.msgcount, c.ext.serialization_format)
                  for c in reader.connections]
        distro = reader.ros_distro or 'unknown'
    if path.is_dir():
        import yaml
        metadata = yaml.safe_load((path / 'metadata.yaml').read_text())
        metadata = metadata['rosbag2_bagfile_information']
        files = list(metadata.get('relative_file_paths', []))
        storage_id = metadata.get('storage_identifier', '')
        size = sum(entry.stat().st_size for entry in os.scandir(path) if entry.is_file())
    else:
        files = [str(path)]
        storage_id = {'.mcap': 'mcap', '.db3': 'sqlite3'}.get(path.suffix, '')
        size = path.stat().st_size
    return BagInfo(files, size, storage_id, distro, duration_ns, start_ns, count, topics)


def format_info(info: BagInfo) -> str:
    """The text rosbag2's ``BagMetadata`` prints (the leading empty line included)."""
    services = [t for t in info.topics if _is_service_event(t[0], t[1])]
    shown = [t for t in info.topics if not _is_service_event(t[0], t[1])]
    pad = ' ' * INDENT
    duration_s, duration_rest_ns = divmod(info.duration_ns, 1_000_000_000)
    lines = ['', 'Files:             ' + ('\n' + pad).join(info.files),
             f'Bag size:          {format_size(info.size_bytes)}',
             f'Storage id:        {info.storage_id}',
             f'ROS Distro:        {info.ros_distro}',
             f'Duration:          {duration_s}.{duration_rest_ns:09d}s',
             f'Start:             {_time_point(info.start_ns)}',
             f'End:               {_time_point(info.start_ns + info.duration_ns)}',
             f'Messages:          {info.message_count - sum(t[2] for t in services)}']
    topic_lines = [f'Topic: {name} | Type: {msgtype} | Count: {n} | '
                   f'Serialization Format: {fmt}' for name, msgtype, n, fmt in shown]
    lines.append('Topic information: ' + ('\n' + pad).join(topic_lines))
    lines.append(f'Service:           {len(services)}')
    service_lines = [
        f'Service: {name[:-len("/_service_event")]} | '
        f'Type: {msgtype[:-len("_Event")]} | Event Count: {n} | Serialization Format: {fmt}'
        for name, msgtype, n, fmt in services]
    lines.append('Service information: ' + ('\n' + pad + '  ').join(service_lines)
                 + ('\n' if service_lines else ''))
    return '\n'.join(lines)


def info_main(args: argparse.Namespace) -> str | None:
    from rosbags.rosbag2 import ReaderError

    try:
        info = read_info(Path(args.bag_path))
    except FileNotFoundError as error:
        return str(error)
    except (ReaderError, KeyError, OSError) as error:
        return f"Failed to read the bag '{args.bag_path}': {error}"
    if args.topic_name:
        for name, msgtype, _, _ in info.topics:
            if not _is_service_event(name, msgtype):
                print(name)
    else:
        print(format_info(info))
    return None
