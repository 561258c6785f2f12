"""The auto-tune loop of the loader-crane paper, through the ROS graph, in one run.

1. ``crane_controller`` starts disabled with an untuned model (K = 0.1 m/s, Td = 0, W = 0) and
   derives its gains from the model (``feedforward_from_gain``: F = 1/K; ``tuning crossover``
   at 0.2 Hz: P = 2 pi 0.2 / K); ``identifier`` starts with ``controller_node:=/crane_controller``.
2. Excite the joint open loop (``crane_excitation``) and record the bag.
3. Call ``/identifier/identify`` on the bag with ``apply``: the identifier fits K, Td, W and
   pushes them into the running controller (atomically).
4. Enable the controller and track trajectory A on the plant; analyse the bag.

"Running" is literal: the controller process lives through all four steps; the plant is
restarted for step 4 (a fresh lockstep run), which the controller notices (its sample time
jumps back) and restarts its trajectory.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

from hydraulic_common.core.atomic_file import write_atomically
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import GetParameters, SetParameters

from hydraulic_scenarios.launch_free import (GraphProbe, LaunchError, ProcessGroup,
                                             check_exit_codes, ros_args)
from hydraulic_scenarios.crane_runs import (IdentificationRun, TrackingRun, analyse_tracking,
                                            load_tracking, plot_tracking,
                                            record_identification, record_tracking)
from hydraulic_interfaces.srv import IdentifyMinimalModel

__all__ = ['UNTUNED_CONTROLLER', 'run_autotune']

UNTUNED_CONTROLLER = {'gain_m_per_s': 0.1, 'dead_time_s': 0.0, 'dead_zone_width': 0.0,
                      'feedforward_from_gain': True, 'tuning': 'crossover',
                      'crossover_hz': 0.2}
MODEL_PARAMETERS = ('gain_m_per_s', 'dead_time_s', 'dead_zone_width')


def _call(probe: GraphProbe, service_type, name: str, request, timeout_s: float):
    client = probe.node.create_client(service_type, name)
    probe.wait_until(client.service_is_ready, timeout_s, f'service {name}')
    future = client.call_async(request)
    probe.wait_until(future.done, timeout_s, f'the answer of {name}')
    return future.result()


def _controller_parameters(probe: GraphProbe, timeout_s: float) -> dict:
    result = _call(probe, GetParameters, '/crane_controller/get_parameters',
                   GetParameters.Request(names=list(MODEL_PARAMETERS)), timeout_s)
    return {name: value.double_value for name, value in zip(MODEL_PARAMETERS, result.values)}


def run_autotune(out_dir: Path, identification: IdentificationRun, tracking: TrackingRun,
                 progress: bool = True, timeout_s: float = 60.0) -> dict:
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    started = time.monotonic()
    probe = GraphProbe('crane_autotune_probe')
    try:
        with ProcessGroup(out_dir / 'logs') as group:
            group.start('crane_controller', 'hydraulic_controllers', 'crane_controller',
                        ros_args({'enabled': False, 'trajectory': tracking.trajectory,
                                  'use_sim_time': True, **UNTUNED_CONTROLLER,
                                  **tracking.controller_parameters}))
            group.start('identifier', 'hydraulic_identification', 'identifier',
                        ros_args({'controller_node': '/crane_controller'}))
            before = _controller_parameters(probe, timeout_s)
            print(f'1. controller running, disabled, untuned: {before}')
            bag = record_identification(identification, out_dir / 'identification', progress)
            print(f'2. excited {identification.duration_s:g} s at '
                  f'{identification.frequency_hz:g} Hz, recorded {bag}')
            answer = _call(probe, IdentifyMinimalModel, '/identifier/identify',
                           IdentifyMinimalModel.Request(bag_path=str(bag.resolve()),
                                                        joint='crane_joint_3', apply=True),
                           timeout_s)
            if not answer.success:
                raise LaunchError(f'identification or push failed: {answer.message}')
            after = _controller_parameters(probe, timeout_s)
            print(f'3. identifier: {answer.message}\n   controller now: {after}')
            result = _call(probe, SetParameters, '/crane_controller/set_parameters',
                           SetParameters.Request(parameters=[Parameter(
                               name='enabled', value=ParameterValue(
                                   type=ParameterType.PARAMETER_BOOL, bool_value=True))]),
                           timeout_s)
            if not result.results[0].successful:
                raise LaunchError(f'enabling the controller failed: {result.results[0].reason}')
            track_bag = record_tracking(tracking, out_dir / 'tracking', progress,
                                        start_controller=False)
            codes = group.stop_all()
    finally:
        probe.close()
    check_exit_codes(codes, out_dir / 'logs')
    data = load_tracking(track_bag)
    metrics = analyse_tracking(data, tracking)
    plot_tracking([(tracking, data)], out_dir / 'tracking.png',
                  f'auto-tuned: K = {after["gain_m_per_s"]:.4f}, Td = '
                  f'{after["dead_time_s"]:.3f}, W = {after["dead_zone_width"]:.3f}')
    print(f'4. tracked trajectory {tracking.trajectory}: peak error '
          f'{metrics["peak_error_true_m"] * 1e3:.2f} mm (true stroke), '
          f'{metrics["peak_error_measured_m"] * 1e3:.2f} mm (encoder)')
    summary = {'controller_before': before, 'controller_after': after,
               'identifier_message': answer.message,
               'model': {'gain': answer.model.gain, 'dead_time_s': answer.model.dead_time,
                         'dead_zone_width': answer.model.dead_zone_width,
                         'verdict': answer.model.verdict,
                         'verdict_reason': answer.model.verdict_reason},
               'tracking': metrics, 'wall_time_s': time.monotonic() - started}
    write_atomically(out_dir / 'metrics.json', json.dumps(summary, indent=2) + '\n')
    return summary
