"""Outputs that are whole or absent: a temporary file in the same directory, then a rename.

``os.replace`` within one directory is atomic on POSIX: a reader, or a writer killed at any
instant (SIGKILL, an exception), sees the old file or the new one, never a half-written one.
ROS-free, so that the cores, the scenarios and the bench share it.
"""

from __future__ import annotations

import os
import tempfile
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator

__all__ = ['atomic_output', 'write_atomically']

# mkstemp makes its files 0600; a result gets the mode an ordinary write would give it.
_UMASK = os.umask(0)
os.umask(_UMASK)


@contextmanager
def atomic_output(path: Path | str) -> Iterator[Path]:
    """``with atomic_output(path) as tmp:`` write ``tmp``; it replaces ``path`` only if the block
    succeeds. An exception half-way leaves the old ``path`` (or none) and no temporary file,
    never a half-written result.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    handle, name = tempfile.mkstemp(prefix=f'.{path.stem}.', suffix=f'.tmp{path.suffix}',
                                    dir=path.parent)
    os.close(handle)
    tmp = Path(name)
    os.chmod(tmp, 0o666 & ~_UMASK)
    try:
        yield tmp
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def write_atomically(path: Path | str, data: str | bytes) -> Path:
    """Write ``data`` to ``path`` via a temporary file and a rename (see :func:`atomic_output`)."""
    with atomic_output(path) as tmp:
        if isinstance(data, str):
            tmp.write_text(data)
        else:
            tmp.write_bytes(data)
    return Path(path)
