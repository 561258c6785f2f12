"""Throughput figures: lockstep real-time factor of every scenario, identification time.

*Real-time factor* of a scenario = simulated time / wall time of the plant's lockstep loop
(from its first step to its last, as plant_sim logs at the end of each run), summed over the
scenario's runs; the scenario's whole wall time (process start, discovery, analysis) is
reported beside it. Each scenario runs in a short configuration (one strategy / one study) so
the bench stays within its time budget; the loop is the same as in the full experiments.
"""

from __future__ import annotations

import math
import re
import subprocess
import time
from pathlib import Path

import numpy as np
from hydraulic_scenarios.launch_free import child_environment, executable_command

__all__ = ['SCENARIOS', 'identification_time', 'scenario_real_time_factor']

# name -> (package, executable, arguments); {out} is the scenario's output directory.
SCENARIOS = {
    'force (state_feedback_integral)': (
        'hydraulic_scenarios', 'force_scenario',
        ['--strategy', 'state_feedback_integral', '--no-static-check', '--no-progress',
         '--out', '{out}']),
    'pwm (step study)': (
        'hydraulic_scenarios', 'pwm_scenario',
        ['--study', 'step', '--no-progress', '--out', '{out}']),
    'stewart (tracking, 1 s)': (
        'hydraulic_scenarios', 'stewart_scenario',
        ['--experiment', 'tracking', '--duration', '1', '--no-progress', '--out', '{out}']),
    'crane (track A, 0.3 periods)': (
        'hydraulic_scenarios', 'crane_scenario',
        ['track', '--trajectory', 'A', '--periods', '0.3', '--no-progress', '--out', '{out}']),
}

_FINISHED = re.compile(r'simulated ([0-9.eE+-]+) s in (\d+) steps and ([0-9.eE+-]+) s of wall time')


def scenario_real_time_factor(name: str, out_dir: Path, timeout_s: float = 600.0,
                              composed: bool = False) -> dict:
    """Run one scenario of :data:`SCENARIOS` (``composed``: its nodes in one process); its
    plant loops' real-time factor."""
    package, executable, arguments = SCENARIOS[name]
    out_dir.mkdir(parents=True, exist_ok=True)
    command = executable_command(package, executable) + [
        argument.format(out=out_dir) for argument in arguments] + (
        ['--composed'] if composed else [])
    started_s = time.monotonic()
    with open(out_dir / 'scenario.log', 'wb') as log:
        result = subprocess.run(command, stdout=log, stderr=subprocess.STDOUT,
                                stdin=subprocess.DEVNULL, env=child_environment(),
                                timeout=timeout_s)
    wall_s = time.monotonic() - started_s
    simulated_s = loop_wall_s = 0.0
    runs = 0
    for path in sorted(out_dir.rglob('*.log')):
        for match in _FINISHED.finditer(path.read_text(errors='replace')):
            simulated_s += float(match.group(1))
            loop_wall_s += float(match.group(3))
            runs += 1
    return {'exit_code': result.returncode, 'plant_runs': runs, 'simulated_s': simulated_s,
            'loop_wall_s': loop_wall_s,
            'real_time_factor': simulated_s / loop_wall_s if loop_wall_s > 0 else math.nan,
            'scenario_wall_s': wall_s}


def identification_time(duration_s: float = 100.0, repeats: int = 3) -> dict:
    """Wall time of ``identify_minimal_model`` on ``duration_s`` of 1 kHz crane data.

    The data: the crane_joint core excited open loop by u = 0.8 sin(2 pi 0.2 t) (the
    excitation node's default), every 1 ms step's input and every encoder sample.
    """
    from hydraulic_identification.core.minimal_model import (IdentificationData,
                                                             identify_minimal_model)
    from hydraulic_plant_sim.core.crane_joint import CraneJointConfig, CraneJointModel

    dt_s = 1e-3
    model = CraneJointModel(CraneJointConfig())
    steps = int(round(duration_s / dt_s))
    command_time = np.arange(steps) * dt_s
    command = 0.8 * np.sin(2 * math.pi * 0.2 * command_time)
    times: dict[int, float] = {}
    strokes: dict[int, float] = {}
    for k in range(steps):
        model.step(float(command[k]), dt_s)
        m = model.measurement()
        times.setdefault(m.stroke_update_count, m.stroke_time_s)
        strokes.setdefault(m.stroke_update_count, m.stroke_m)
    keys = sorted(times)
    data = IdentificationData(command_time, command, np.array([times[k] for k in keys]),
                              np.array([strokes[k] for k in keys]), source='bench')
    seconds = []
    fit = None
    for _ in range(repeats):
        started = time.perf_counter()
        fit = identify_minimal_model(data)
        seconds.append(time.perf_counter() - started)
    return {'data_s': duration_s, 'inputs': steps, 'encoder_samples': len(keys),
            'seconds_median': float(np.median(seconds)), 'seconds': seconds,
            'success': bool(getattr(fit, 'success', True))}
