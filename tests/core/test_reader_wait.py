"""The reader wait of a realtime controller (hydraulic_common.core.reader_wait): a latch that
holds the first answer until nothing is missing, or until its timeout, then never again."""

from __future__ import annotations

import pytest

from hydraulic_common.core.reader_wait import ReaderWait, ReaderWaitConfig


def test_holds_while_a_reader_is_missing_and_opens_for_good_once_none_is():
    wait = ReaderWait(ReaderWaitConfig(command_readers_min=2, timeout_s=5.0))
    missing = [['valve_command: 1 of 2 readers matched']]
    assert not wait.admit(10.0, lambda: missing[0])
    assert not wait.admit(10.4, lambda: missing[0])
    missing[0] = []
    assert wait.admit(10.5, lambda: missing[0])
    assert (wait.held, wait.waited_s, wait.missing_at_timeout) == (2, 0.5, ())

    def never_asked():
        raise AssertionError('an open latch asks nothing')

    assert wait.admit(11.0, never_asked)


def test_the_timeout_opens_it_and_keeps_what_was_missing():
    wait = ReaderWait(ReaderWaitConfig(timeout_s=0.25))
    short = ['~/status: 0 of 1 readers matched']
    assert not wait.admit(1.0, lambda: short)
    assert not wait.admit(1.2, lambda: short)
    assert wait.admit(1.25, lambda: short)
    assert wait.missing_at_timeout == tuple(short) and wait.held == 2


@pytest.mark.parametrize('enabled, timeout_s', [(False, 2.0), (True, 0.0)])
def test_disabled_or_zero_timeout_never_holds(enabled, timeout_s):
    wait = ReaderWait(ReaderWaitConfig(command_readers_min=3, timeout_s=timeout_s), enabled)
    assert wait.admit(0.0, lambda: ['valve_command: 0 of 3 readers matched'])
    assert wait.held == 0


@pytest.mark.parametrize('values', [dict(command_readers_min=-1), dict(command_readers_min=1.5),
                                    dict(command_readers_min=True), dict(timeout_s=-0.1),
                                    dict(timeout_s=float('nan')), dict(timeout_s=float('inf'))])
def test_bad_configuration_is_refused_by_name(values):
    with pytest.raises(ValueError, match=next(iter(values)).replace('timeout_s', 'timeout')):
        ReaderWaitConfig(**values)
