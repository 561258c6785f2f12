"""The one error of reading and writing bags, and how a command line reports it."""

from __future__ import annotations

import functools
import sys
from typing import Callable

__all__ = ['BagError', 'reports_bag_errors', 'one_line']


class BagError(Exception):
    """A bag cannot be written or read as asked; the message names the file and the defect."""


def reports_bag_errors(program: str, *also: type[BaseException]):
    """Decorator for a command-line ``main``: a :class:`BagError` (or one of ``also``) becomes
    one line ``program: message`` on stderr and exit code 2 - never a traceback."""
    errors = (BagError, *also)

    def decorate(main: Callable[..., int]) -> Callable[..., int]:
        @functools.wraps(main)
        def guarded(*args, **kwargs) -> int:
            try:
                return main(*args, **kwargs)
            except errors as error:
                print(f'{program}: {" ".join(str(error).split())}', file=sys.stderr)
                return 2
        return guarded
    return decorate


def one_line(error: BaseException, limit: int = 300) -> str:
    """``Type: message`` on one line, at most ``limit`` characters (YAML errors span many)."""
    text = ' '.join(f'{type(error).__name__}: {error}'.split())
    return text if len(text) <= limit else text[:limit - 3] + '...'
