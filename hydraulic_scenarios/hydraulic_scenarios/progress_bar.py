"""A one-line progress bar for long runs (plain lines when the stream is not a terminal)."""

from __future__ import annotations

import sys

__all__ = ['ProgressBar']


class ProgressBar:
    """``[#####.....]  42 %  1.7 / 4.0 s`` on one terminal line (plain lines when not a tty)."""

    def __init__(self, total: float, label: str, stream=sys.stderr, width: int = 30) -> None:
        self.total, self.label, self.stream, self.width = total, label, stream, width
        self._last_shown = -1
        self._tty = stream.isatty()

    def show(self, done: float) -> None:
        fraction = 0.0 if self.total <= 0 else min(1.0, max(0.0, done / self.total))
        percent = int(fraction * 100)
        step = percent if self._tty else percent // 10 * 10
        if step == self._last_shown:
            return
        self._last_shown = step
        filled = int(fraction * self.width)
        text = (f'{self.label} [{"#" * filled}{"." * (self.width - filled)}] {percent:3d} %  '
                f'{done:.1f} / {self.total:.1f} s')
        self.stream.write(('\r' + text) if self._tty else (text + '\n'))
        self.stream.flush()

    def close(self) -> None:
        if self._tty:
            self.stream.write('\n')
            self.stream.flush()
