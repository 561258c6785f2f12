"""sanitize_valve_command: the one gate between a ValveCommand message and a valve current."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hydraulic_common.core.valve_command import (UNIT_AMPERE, UNIT_NORMALIZED, CommandRejected,
                                                 sanitize_valve_command)

RATED_A = 0.02


# --- whole-command rejection ----------------------------------------------------------------

@pytest.mark.parametrize('current', [[], [0.01], [0.01, 0.01, 0.01, 0.01]])
def test_wrong_number_of_currents_rejects_the_command_naming_both_sizes(current) -> None:
    with pytest.raises(CommandRejected) as caught:
        sanitize_valve_command(current, UNIT_AMPERE, valve_count=3, rated_current_a=RATED_A)
    assert str(caught.value) == f'expected 3 valve current(s), got {len(current)}'
    assert caught.value.reason == str(caught.value)


@pytest.mark.parametrize('unit', [2, 7, 255, -1])
def test_unknown_unit_rejects_the_command_naming_the_unit(unit: int) -> None:
    with pytest.raises(CommandRejected, match=f'unknown unit {unit}'):
        sanitize_valve_command([0.0], unit, valve_count=1, rated_current_a=RATED_A)


@pytest.mark.parametrize('bad', [math.nan, math.inf, -math.inf])
@pytest.mark.parametrize('unit', [UNIT_AMPERE, UNIT_NORMALIZED])
def test_one_non_finite_entry_rejects_the_whole_command_naming_the_valve(bad, unit) -> None:
    with pytest.raises(CommandRejected) as caught:
        sanitize_valve_command([0.001, 0.002, bad], unit, valve_count=3,
                               rated_current_a=RATED_A)
    reason = str(caught.value)
    assert reason.startswith('valve 2: non-finite current')
    assert str(bad) in reason


def test_size_is_checked_before_the_values() -> None:
    with pytest.raises(CommandRejected, match='expected 2'):
        sanitize_valve_command([math.nan], UNIT_AMPERE, valve_count=2, rated_current_a=RATED_A)


def test_command_rejected_is_an_exception_carrying_its_reason() -> None:
    error = CommandRejected('why')
    assert isinstance(error, Exception)
    assert error.reason == 'why' and str(error) == 'why'


# --- units and clamping -------------------------------------------------------------------

def test_ampere_values_within_rating_pass_unchanged_and_unflagged() -> None:
    current = [0.0, 0.0125, -0.02, 0.02]
    out, clamped = sanitize_valve_command(current, UNIT_AMPERE, 4, RATED_A)
    assert out == current
    assert clamped is False


def test_normalized_unit_scales_by_the_rated_current() -> None:
    out, clamped = sanitize_valve_command([0.5, -0.25, 1.0, 0.0], UNIT_NORMALIZED, 4,
                                          rated_current_a=0.04)
    assert out == [0.02, -0.01, 0.04, 0.0]
    assert clamped is False


@pytest.mark.parametrize('unit, value, expected', [
    (UNIT_AMPERE, 0.05, RATED_A),
    (UNIT_AMPERE, -1e300, -RATED_A),
    (UNIT_NORMALIZED, 1.5, RATED_A),
    (UNIT_NORMALIZED, -2.0, -RATED_A),
])
def test_values_beyond_the_rating_are_clamped_and_flagged(unit, value, expected) -> None:
    out, clamped = sanitize_valve_command([0.001, value], unit, 2, RATED_A)
    assert out == [0.001 * (RATED_A if unit == UNIT_NORMALIZED else 1.0), expected]
    assert clamped is True


def test_accepts_any_sequence_type_such_as_a_message_array() -> None:
    from array import array  # rosidl stores float64[] as array('d')

    out, _ = sanitize_valve_command(array('d', [0.01, -0.01]), UNIT_AMPERE, 2, RATED_A)
    assert out == [0.01, -0.01]
    assert all(type(value) is float for value in out)


# --- fuzz -----------------------------------------------------------------------------------

_SPECIALS = [math.nan, math.inf, -math.inf, 1e308, -1e308, 1e-320, -0.0, 0.0, 1.0, -1.0,
             RATED_A, -RATED_A]
_MAX_SIZE = 7


def _expected_outcome(values: list[float], unit: int, valve_count: int, rated_a: float):
    """The contract restated: None for a rejection, else (currents, clamped)."""
    if len(values) != valve_count or unit not in (UNIT_AMPERE, UNIT_NORMALIZED):
        return None
    if not all(math.isfinite(value) for value in values):
        return None
    scale = rated_a if unit == UNIT_NORMALIZED else 1.0
    amps = [value * scale for value in values]
    return ([min(rated_a, max(-rated_a, amp)) for amp in amps],
            any(abs(amp) > rated_a for amp in amps))


def test_seeded_random_fuzz_never_yields_a_non_finite_or_out_of_range_current() -> None:
    rng = np.random.default_rng(0)
    trials = 100_000
    # Everything drawn up front; each trial takes one row.
    valve_counts = rng.integers(1, _MAX_SIZE, trials)
    wrong_size = rng.random(trials) < 0.1
    sizes = np.where(wrong_size, rng.integers(0, _MAX_SIZE + 1, trials), valve_counts)
    units = rng.choice([UNIT_AMPERE, UNIT_NORMALIZED, UNIT_AMPERE, UNIT_NORMALIZED, 2, 255],
                       trials)
    rated = rng.choice([RATED_A, 0.5, 3.0], trials)
    magnitudes = 10.0 ** rng.uniform(-4.0, 3.0, (trials, 1))
    values = rng.normal(0.0, 1.0, (trials, _MAX_SIZE)) * magnitudes
    special = rng.random((trials, _MAX_SIZE)) < 0.05
    values[special] = rng.choice(_SPECIALS, int(special.sum()))
    accepted = rejected = 0
    for row, size, unit, valve_count, rated_a in zip(values.tolist(), sizes.tolist(),
                                                     units.tolist(), valve_counts.tolist(),
                                                     rated.tolist()):
        command = row[:size]
        expected = _expected_outcome(command, unit, valve_count, rated_a)
        try:
            out, clamped = sanitize_valve_command(command, unit, valve_count, rated_a)
        except CommandRejected as error:
            rejected += 1
            assert expected is None, f'{command} (unit {unit}) rejected: {error}'
            assert str(error)
            continue
        accepted += 1
        assert expected is not None, f'{command} (unit {unit}) should have been rejected'
        assert len(out) == valve_count
        assert all(math.isfinite(value) and abs(value) <= rated_a for value in out), out
        assert (out, clamped) == expected
    # The fuzz exercised both outcomes in earnest.
    assert accepted > trials // 4 and rejected > trials // 10


# --- CommandGate: the plant's whole decision on one message -----------------------------------

def _gate(valve_count: int = 1):
    from hydraulic_common.core.valve_command import CommandGate
    return CommandGate(valve_count, RATED_A)


def _admit(gate, current=(0.01,), unit=UNIT_AMPERE, sequence=5, stamp_s=0.005, now_s=0.005,
           latest=5, max_age_s=0.02, tolerance_s=0.005):
    return gate.admit(list(current), unit, sequence, stamp_s, now_s, latest, max_age_s,
                      tolerance_s)


@pytest.mark.parametrize('changes, kind', [
    ({'current': (math.nan,)}, 'malformed'),
    ({'current': (0.01, 0.01)}, 'malformed'),
    ({'unit': 9}, 'malformed'),
    ({'stamp_s': math.nan}, 'malformed'),
    ({'sequence': 6}, 'future'),                          # sample 6 not published yet
    ({'stamp_s': 0.0101}, 'future'),                       # beyond now + tolerance
    ({'stamp_s': 0.005 - 0.0201}, 'stale'),                # older than the watchdog timeout
])
def test_gate_rejects_by_kind_and_counts(changes, kind) -> None:
    gate = _gate()
    with pytest.raises(CommandRejected) as caught:
        _admit(gate, **changes)
    assert caught.value.kind == kind
    assert gate.rejected[kind] == 1 and gate.rejected_total == 1 and gate.accepted == 0


def test_gate_rejects_an_answer_to_an_older_sample_than_the_last_accepted() -> None:
    gate = _gate()
    _admit(gate, sequence=5)
    _admit(gate, sequence=5)                               # the same sample again: fine
    with pytest.raises(CommandRejected, match='older than 5') as caught:
        _admit(gate, sequence=4, stamp_s=0.004)
    assert caught.value.kind == 'stale'
    assert gate.accepted == 2 and gate.last_sequence == 5


def test_gate_accepts_an_all_zero_command_whatever_its_stamp() -> None:
    gate = _gate(2)
    # A stopping controller's last command, stamped with a wall clock, in a lockstep run.
    assert _admit(gate, current=(0.0, -0.0), stamp_s=1.8e9) == ([0.0, -0.0], False)
    with pytest.raises(CommandRejected):
        _admit(gate, current=(0.0, 1e-3), stamp_s=1.8e9)   # not if any valve is driven


def test_gate_clamps_and_counts_clamps() -> None:
    gate = _gate()
    assert _admit(gate, current=(1.0,)) == ([RATED_A], True)
    assert _admit(gate, current=(-0.5,), unit=UNIT_NORMALIZED) == ([-0.5 * RATED_A], False)
    assert gate.clamped == 1 and gate.accepted == 2
