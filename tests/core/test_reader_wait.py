"""The reader wait of a realtime controller (hydraulic_common.core.reader_wait): a latch that
holds the first answer until nothing has been missing for its settle time, or until its timeout,
then never again."""

from __future__ import annotations

import pytest

from hydraulic_common.core.reader_wait import ReaderWait, ReaderWaitConfig


def test_holds_while_a_reader_is_missing_and_opens_for_good_once_none_is():
    wait = ReaderWait(ReaderWaitConfig(command_readers_min=2, timeout_s=5.0, settle_s=0.0))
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
    wait = ReaderWait(ReaderWaitConfig(timeout_s=0.25, settle_s=0.0))
    short = ['~/status: 0 of 1 readers matched']
    assert not wait.admit(1.0, lambda: short)
    assert not wait.admit(1.2, lambda: short)
    assert wait.admit(1.25, lambda: short)
    assert wait.missing_at_timeout == tuple(short) and wait.held == 2


def test_a_fresh_match_is_held_for_the_settle_time_from_the_moment_it_was_seen():
    """The readers' participants match the writer after it has matched them."""
    wait = ReaderWait(ReaderWaitConfig(timeout_s=5.0, settle_s=0.125))
    missing = [['valve_command: 1 of 2 readers matched']]
    assert not wait.admit(10.0, lambda: missing[0])
    missing[0] = []
    wait.observe(10.25, lambda: missing[0])         # the poll between samples sees the match
    assert not wait.admit(10.3125, lambda: missing[0])
    assert not wait.admit(10.3671875, lambda: missing[0])
    assert wait.admit(10.375, lambda: missing[0])
    assert wait.held == 3 and wait.missing_at_timeout == () and wait.waited_s == 0.375


def test_a_reader_lost_during_the_settle_restarts_it():
    wait = ReaderWait(ReaderWaitConfig(timeout_s=5.0, settle_s=0.125))
    missing = [[]]
    wait.observe(1.0, lambda: missing[0])
    missing[0] = ['~/status: 1 of 2 readers matched']     # another reader appears in the graph
    wait.observe(1.0625, lambda: missing[0])
    missing[0] = []
    assert not wait.admit(1.125, lambda: missing[0])      # matched again at 1.125 only
    assert not wait.admit(1.1875, lambda: missing[0])
    assert wait.admit(1.25, lambda: missing[0])


def test_a_match_older_than_the_settle_at_the_first_sample_holds_nothing():
    """A composed loop, or a controller started before its plant."""
    wait = ReaderWait(ReaderWaitConfig(command_readers_min=1, timeout_s=5.0, settle_s=0.125))
    wait.observe(0.0, lambda: [])
    wait.observe(0.5, lambda: [])
    assert wait.admit(0.625, lambda: []) and wait.held == 0

    def never_asked():
        raise AssertionError('an open latch asks nothing')

    wait.observe(0.75, never_asked)


def test_no_reader_at_all_leaves_nothing_to_settle():
    """A controller nobody listens to (none listed, no minimum): no match, no hold."""
    wait = ReaderWait(ReaderWaitConfig(timeout_s=5.0, settle_s=0.125))
    wait.observe(0.0, lambda: [])
    assert wait.admit(0.0625, lambda: [], lambda: 0) and wait.held == 0
    held = ReaderWait(ReaderWaitConfig(timeout_s=5.0, settle_s=0.125))
    held.observe(0.0, lambda: [])
    assert not held.admit(0.0625, lambda: [], lambda: 1)      # one matched: it settles


def test_the_timeout_opens_it_during_the_settle():
    wait = ReaderWait(ReaderWaitConfig(timeout_s=0.0625, settle_s=1.0))
    assert not wait.admit(2.0, lambda: [])
    assert wait.admit(2.0625, lambda: [])
    assert wait.missing_at_timeout == () and wait.held == 1


@pytest.mark.parametrize('enabled, timeout_s', [(False, 2.0), (True, 0.0)])
def test_disabled_or_zero_timeout_never_holds(enabled, timeout_s):
    wait = ReaderWait(ReaderWaitConfig(command_readers_min=3, timeout_s=timeout_s), enabled)
    assert wait.admit(0.0, lambda: ['valve_command: 0 of 3 readers matched'])
    assert wait.held == 0


@pytest.mark.parametrize('values', [dict(command_readers_min=-1), dict(command_readers_min=1.5),
                                    dict(command_readers_min=True), dict(timeout_s=-0.1),
                                    dict(timeout_s=float('nan')), dict(timeout_s=float('inf')),
                                    dict(settle_s=-1.0), dict(settle_s=float('nan'))])
def test_bad_configuration_is_refused_by_name(values):
    name = next(iter(values))
    with pytest.raises(ValueError, match=name.replace('timeout_s', 'timeout').replace(
            'settle_s', 'reader_settle_s')):
        ReaderWaitConfig(**values)
