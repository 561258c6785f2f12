"""Command lines that answer bad input with one line on stderr, never a traceback (ROS-free).

:class:`ArgumentParser` is argparse's, except that an error is the single line
``prog: message`` and exit code 2 (argparse prints its usage block first: several lines in
which the culprit is the last). The converters below are ``type=`` functions that name the
value and say what was expected; argparse adds the option's name. :func:`env_default` checks
a default taken from the environment the same way, naming the variable.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
from pathlib import Path
from typing import Callable, NoReturn, TypeVar

__all__ = ['ArgumentParser', 'finite_float', 'positive_float', 'non_negative_float',
           'positive_int', 'non_negative_int', 'positive_float_list', 'output_directory',
           'env_default', 'fail']

T = TypeVar('T')


class ArgumentParser(argparse.ArgumentParser):
    """argparse, with every error on one line: ``prog: message`` on stderr, exit code 2."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f'{self.prog}: {" ".join(message.split())}\n')


def fail(program: str, message: str) -> NoReturn:
    """Leave with ``program: message`` (one line) on stderr and exit code 2."""
    print(f'{program}: {" ".join(str(message).split())}', file=sys.stderr)
    raise SystemExit(2)


def finite_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f'{text!r} is not a number') from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f'{text!r} is not a finite number')
    return value


def _integer(text: str) -> int:
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f'{text!r} is not an integer') from None


def _bounded(convert: Callable[[str], T], accept: Callable[[T], bool], what: str,
             name: str) -> Callable[[str], T]:
    def check(text: str) -> T:
        value = convert(text)
        if not accept(value):
            raise argparse.ArgumentTypeError(f'{text!r} {what}')
        return value

    check.__name__ = name
    return check


positive_float = _bounded(finite_float, lambda v: v > 0.0, 'is not a positive number',
                          'positive_float')
non_negative_float = _bounded(finite_float, lambda v: v >= 0.0, 'is negative',
                              'non_negative_float')
positive_int = _bounded(_integer, lambda v: v >= 1, 'is not a positive integer', 'positive_int')
non_negative_int = _bounded(_integer, lambda v: v >= 0, 'is negative', 'non_negative_int')


def positive_float_list(text: str) -> list[float]:
    """``'10,50,100'`` -> ``[10.0, 50.0, 100.0]``, each positive."""
    parts = [part.strip() for part in text.split(',')]
    if not text.strip() or not all(parts):
        raise argparse.ArgumentTypeError(f'{text!r} is not a comma-separated list of numbers')
    return [positive_float(part) for part in parts]


def output_directory(text: str) -> Path:
    """A directory that exists or can be made: not a file, not under one, writable."""
    path = Path(text)
    if path.exists() and not path.is_dir():
        raise argparse.ArgumentTypeError(f'{text!r} exists and is not a directory')
    parent = path
    while not parent.exists():                 # the nearest existing ancestor must take it
        parent = parent.parent
    if not parent.is_dir():
        raise argparse.ArgumentTypeError(f'{text!r}: {str(parent)!r} is not a directory')
    if not os.access(parent, os.W_OK | os.X_OK):
        raise argparse.ArgumentTypeError(f'{text!r}: {str(parent)!r} is not writable')
    return path


def env_default(parser: argparse.ArgumentParser, name: str, default: T,
                convert: Callable[[str], T]) -> T:
    """``convert(os.environ[name])`` if set, else ``default``; a bad value is a parser error
    naming the variable."""
    text = os.environ.get(name)
    if text is None:
        return default
    try:
        return convert(text)
    except argparse.ArgumentTypeError as error:
        parser.error(f'environment variable {name}: {error}')
