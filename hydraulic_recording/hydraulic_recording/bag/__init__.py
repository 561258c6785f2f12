"""rosbag2 bags, ROS-free (``mcap``, ``rosbags``, numpy): one module per job.

- :mod:`~hydraulic_recording.bag.writer`: :class:`BagSink` (what the recorder receives, MCAP or
  sqlite3, flushed so that a kill loses at most ``flush_period_s``) and :class:`McapBagWriter`;
- :mod:`~hydraulic_recording.bag.verify`: :func:`verify_mcap`, every CRC of an MCAP file;
- :mod:`~hydraulic_recording.bag.reader`: :func:`read_bag`, the one reader of every analysis;
- :mod:`~hydraulic_recording.bag.columns`: :func:`read_bag_columns`, chosen fields as arrays
  through a hand-written MCAP/CDR scanner, with ``read_bag``'s checks and errors;
- :mod:`~hydraulic_recording.bag.salvage`: :func:`salvage_bag`, a complete bag out of a
  recording that was never closed;
- :mod:`~hydraulic_recording.bag.compact`: :func:`compact_bag`, chosen topics of a bag copied
  unchanged into a compressed MCAP bag (the sample bags in ``bags/``);
- shared by them: :mod:`~hydraulic_recording.bag.errors` (:class:`BagError`),
  :mod:`~hydraulic_recording.bag.layout` (what a bag on disk is) and
  :mod:`~hydraulic_recording.bag.message_types`.

The public names of all of them can be imported from here (``from hydraulic_recording.bag
import read_bag``). They are looked up when first used, not imported with the package: the
recorder imports only the writing side, and must not pay at start-up for the reader
(``rosbags.highlevel``) and the verifier (``mcap.reader``), about a second on a loaded machine.
"""

from __future__ import annotations

import importlib

#: Public name -> the module that defines it.
_HOMES = {
    'BagError': 'errors', 'reports_bag_errors': 'errors',
    'COUNTS_FILE': 'layout',
    'default_typestore': 'message_types', 'register_type': 'message_types',
    'full_definition': 'message_types',
    'STORAGES': 'writer', 'BagSink': 'writer', 'TopicCount': 'writer', 'McapBagWriter': 'writer',
    'DamagedChunk': 'verify', 'McapCheck': 'verify', 'verify_mcap': 'verify',
    'BagContents': 'reader', 'read_bag': 'reader', 'read_messages': 'reader',
    'stamp_s': 'reader', 'require_finite': 'reader',
    'BagColumns': 'columns', 'read_bag_columns': 'columns',
    'SalvageReport': 'salvage', 'salvage_bag': 'salvage',
    'compact_bag': 'compact',
}

__all__ = list(_HOMES)


def __getattr__(name: str):
    home = _HOMES.get(name)
    if home is None:
        raise AttributeError(f'module {__name__!r} has no attribute {name!r}')
    value = getattr(importlib.import_module(f'{__name__}.{home}'), name)
    globals()[name] = value     # looked up once
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_HOMES))
