"""Offline analysis of recorded runs of the Yaman PWM force sensor; ROS-free (rosbags only).

Figures computed from the bag alone:

* settled oscillation band: peak-to-peak of the *measured* (LVDT, quantised) deflection over
  the final window, in um and N (x spring rate), and the time to settle: the first instant
  after which the deflection stays inside that band widened by one LVDT count on each side;
* disturbance rejection: amplitude of the deflection at the disturbance frequency (a
  least-squares sinusoid over whole periods, so the PWM ripple does not leak in) over the
  amplitude of the disturbance piston's motion; rejection holds while the ratio is below 1
  (the loop attenuates the disturbance), and breaks down where it crosses 1;
* piston step: 63.2 % time constant and the band of the settled piston position.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Sequence

import numpy as np

from hydraulic_common.core.topics import FORCE_SENSOR_STATE, VALVE_COMMAND, recorded
from hydraulic_identification.core.closed_loop_bag import closed_loop_arrays
from hydraulic_scenarios.core.response_metrics import fit_sinusoid, window

__all__ = ['STATE_TOPIC', 'COMMAND_TOPIC', 'PAPER_BAND_UM', 'PAPER_PISTON_BAND_MM',
           'PAPER_TIME_CONSTANT_S', 'PAPER_REJECTION_BREAKDOWN_HZ', 'BandResult',
           'load_pwm_run', 'settled_band', 'rejection_ratio', 'breakdown_frequency',
           'time_constant', 'answered_fraction']

STATE_TOPIC = recorded(FORCE_SENSOR_STATE)
COMMAND_TOPIC = recorded(VALVE_COMMAND)
STATE_TYPE = 'hydraulic_interfaces/msg/ForceSensorState'

#: Fig. 14: oscillation band of the measured deflection per pulse frequency [um]; at 10 Hz
#: (and 10-15 Hz) the text reports no equilibrium at all.
PAPER_BAND_UM = {50.0: 120.0, 100.0: 80.0, 200.0: 50.0}
#: Fig. 11 (Keles & Ercan's closed-loop piston step, Kp = 20): position band [mm].
PAPER_PISTON_BAND_MM = {10.0: 6.0, 50.0: 1.5}
#: Fig. 11/12: time constants of the piston step at Kp = 20 [s].
PAPER_TIME_CONSTANT_S = (0.065, 0.075)
#: Text: the spring length stays nearly constant up to about 8 Hz, deviates from 8-10 Hz.
PAPER_REJECTION_BREAKDOWN_HZ = (8.0, 10.0)


def load_pwm_run(bag_path: Path) -> dict[str, np.ndarray]:
    """Arrays of one recorded run, one entry per sample (a repeated first sample dropped).

    Raises :class:`~hydraulic_recording.bag.BagError` for any unusable bag.
    """
    return closed_loop_arrays(bag_path, STATE_TOPIC, STATE_TYPE, {
        'deflection_m': 'deflection', 'force_n': 'force', 'control_position_m': 'control_position',
        'disturbance_position_m': 'disturbance_position', 'valve_current_a': 'valve_current',
        'valve_current_mean_a': 'valve_current_mean'}, COMMAND_TOPIC)


def answered_fraction(run: dict[str, np.ndarray]) -> tuple[int, int, int]:
    """``(samples, missing sample numbers, samples without an answering command)``."""
    sequence = run['sequence']
    if not len(sequence):
        return 0, 0, 0
    missing = int(sequence[-1] + 1 - len(sequence))
    unanswered = len(set(sequence.tolist()) - set(run['command_sequence'].tolist()))
    return int(len(sequence)), missing, int(unanswered)


@dataclass(frozen=True)
class BandResult:
    """The settled oscillation of a signal."""

    band: float                   # peak-to-peak over the final window [unit of y]
    mean: float                   # mean over the final window [unit of y]
    settling_time_s: float | None  # first time after which y stays in the widened band
    window_s: tuple[float, float]

    def as_dict(self) -> dict:
        return asdict(self)


def settled_band(t_s: np.ndarray, y: np.ndarray, final_window_s: float,
                 tolerance: float, start_s: float = 0.0) -> BandResult:
    """Band of ``y`` over its last ``final_window_s`` and when ``y`` entered it for good.

    ``tolerance`` widens the band on each side for the settling test (one LVDT count: a
    reading one count outside the settled band is the same oscillation, quantised).
    """
    t_s, y = np.asarray(t_s, float), np.asarray(y, float)
    end = float(t_s[-1])
    final = window(t_s, end - final_window_s, end + 1.0)
    if final.sum() < 2:
        raise ValueError('the final window holds fewer than two samples')
    low, high = float(np.min(y[final])), float(np.max(y[final]))
    after = t_s >= start_s
    outside = np.nonzero(after & ((y < low - tolerance) | (y > high + tolerance)))[0]
    if len(outside) == 0:
        settling = 0.0
    else:
        settling = float(t_s[outside[-1] + 1]) - start_s if outside[-1] + 1 < len(t_s) \
            else None
    if settling is not None and settling > end - final_window_s - start_s:
        settling = None               # it left the band inside the final window: not settled
    # A growing oscillation fills its final window only at the end: not settled either.
    middle = end - final_window_s / 2
    first_half = final & (t_s < middle)
    second_half = final & (t_s >= middle)
    if first_half.any() and second_half.any():
        early = float(np.ptp(y[first_half]))
        late = float(np.ptp(y[second_half]))
        if late > 1.2 * early + 2.0 * tolerance:
            settling = None
    return BandResult(high - low, float(np.mean(y[final])), settling,
                      (end - final_window_s, end))


def rejection_ratio(t_s: np.ndarray, deflection_m: np.ndarray,
                    disturbance_position_m: np.ndarray, frequency_hz: float,
                    start_s: float) -> dict:
    """Deflection amplitude / disturbance amplitude at ``frequency_hz`` over whole periods."""
    t_s = np.asarray(t_s, float)
    periods = math.floor((t_s[-1] - start_s) * frequency_hz + 1e-9)
    if periods < 1:
        raise ValueError(f'need at least one whole period of {frequency_hz} Hz after '
                         f'{start_s} s')
    end = start_s + periods / frequency_hz
    mask = (t_s >= start_s - 1e-9) & (t_s < end - 1e-9)
    deflection = fit_sinusoid(t_s[mask], np.asarray(deflection_m)[mask], frequency_hz)
    disturbance = fit_sinusoid(t_s[mask], np.asarray(disturbance_position_m)[mask],
                               frequency_hz)
    return {'frequency_hz': frequency_hz, 'periods': periods,
            'deflection_amplitude_m': deflection.amplitude,
            'disturbance_amplitude_m': disturbance.amplitude,
            'ratio': deflection.amplitude / disturbance.amplitude
            if disturbance.amplitude > 0.0 else math.nan}


def breakdown_frequency(frequencies_hz: Sequence[float], ratios: Sequence[float],
                        bound: float = 1.0) -> float | None:
    """Lowest frequency where ``ratio`` reaches ``bound`` (linear interpolation), or None."""
    pairs = sorted(zip(frequencies_hz, ratios))
    for (f0, r0), (f1, r1) in zip(pairs[:-1], pairs[1:]):
        if r0 < bound <= r1:
            return f0 + (bound - r0) * (f1 - f0) / (r1 - r0)
    if pairs and pairs[0][1] >= bound:
        return pairs[0][0]
    return None


def time_constant(t_s: np.ndarray, y: np.ndarray, start_s: float, final_value: float,
                  initial_value: float = 0.0) -> float | None:
    """Time from ``start_s`` until ``y`` first covers 63.2 % of the step (``1 - 1/e``)."""
    t_s, y = np.asarray(t_s, float), np.asarray(y, float)
    level = initial_value + (1.0 - math.exp(-1.0)) * (final_value - initial_value)
    after = t_s >= start_s
    sign = 1.0 if final_value >= initial_value else -1.0
    reached = np.nonzero(after & (sign * (y - level) >= 0.0))[0]
    if not len(reached):
        return None
    k = reached[0]
    if k == 0 or not after[k - 1]:
        return float(t_s[k] - start_s)
    # Interpolate between the samples around the crossing (the loop is sampled at 1 ms).
    t0, t1, y0, y1 = t_s[k - 1], t_s[k], y[k - 1], y[k]
    return float(t0 + (level - y0) * (t1 - t0) / (y1 - y0) - start_s)
