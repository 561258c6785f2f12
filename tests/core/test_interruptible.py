"""hydraulic_scenarios.processes.interruptible: a command's ``main`` ends on Ctrl-C or SIGTERM
with one line and exit code 130, its process groups stopped on the way out."""

from __future__ import annotations

import os
import signal

import pytest

from hydraulic_scenarios.processes import INTERRUPTED_EXIT_CODE, interruptible


def test_sigterm_ends_main_like_ctrl_c_with_one_line_and_130(capsys):
    unwound = []

    @interruptible('demo', 'its nodes were stopped')
    def main() -> int:
        try:
            os.kill(os.getpid(), signal.SIGTERM)
            for _ in range(10 ** 6):            # the handler raises at the next bytecode
                pass
            return 0
        finally:
            unwound.append(True)                # a ProcessGroup's __exit__ runs here

    before = signal.getsignal(signal.SIGTERM)
    assert main() == INTERRUPTED_EXIT_CODE == 130
    assert unwound == [True]
    assert capsys.readouterr().err == 'demo: interrupted; its nodes were stopped\n'
    assert signal.getsignal(signal.SIGTERM) is before       # restored


def test_ctrl_c_gives_130_and_a_normal_return_passes_through(capsys):
    @interruptible('demo')
    def interrupted() -> int:
        raise KeyboardInterrupt

    @interruptible('demo')
    def normal(code: int) -> int:
        return code

    assert interrupted() == 130
    assert normal(3) == 3
    assert capsys.readouterr().err == 'demo: interrupted; its nodes were stopped\n'


def test_other_errors_are_not_swallowed():
    @interruptible('demo')
    def broken() -> int:
        raise ValueError('bad input')

    with pytest.raises(ValueError, match='bad input'):
        broken()
