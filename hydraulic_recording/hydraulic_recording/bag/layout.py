"""What a bag on disk is: a rosbag2 directory (``metadata.yaml`` beside its storage files) or
one ``.mcap`` / ``.db3`` storage file, and the recorder's counts sidecar beside them."""

from __future__ import annotations

from pathlib import Path

from hydraulic_recording.bag.errors import BagError

__all__ = ['COUNTS_FILE', 'STORAGE_SUFFIXES', 'storage_files', 'check_is_bag']

#: Sidecar in the bag directory: per topic, messages received and written (JSON).
COUNTS_FILE = 'recorder_counts.json'
STORAGE_SUFFIXES = ('.mcap', '.db3')


def storage_files(path: Path) -> list[Path]:
    """The storage files (``.mcap``, ``.db3``) of the bag directory ``path``, by name."""
    return sorted(p for p in path.iterdir() if p.suffix in STORAGE_SUFFIXES and p.is_file())


def check_is_bag(path: Path) -> None:
    """:class:`BagError` unless ``path`` is a closed bag directory or a storage file."""
    if not path.exists():
        raise BagError(f'{path}: no such bag')
    if path.is_dir():
        if not (path / 'metadata.yaml').is_file():
            if storage_files(path):
                raise BagError(f'{path} has no metadata.yaml: the recording was never closed '
                               f'(recorder killed?); "salvage_bag {path}" makes a readable '
                               f'copy of what it holds')
            raise BagError(f'{path} is not a rosbag2 bag (no metadata.yaml)')
    elif path.suffix not in STORAGE_SUFFIXES:
        raise BagError(f'{path} is not a rosbag2 bag (a directory with metadata.yaml, or an '
                       f'.mcap or .db3 file)')
