"""A matrix of bad parameter requests for every node, generated from the nodes' own tables.

For every row of every node's table (plant_sim once per model) the test derives the requests a
user could get wrong - below/above the range, NaN and infinity, the wrong type, an unknown
choice, any change of a read-only row, a list with a NaN - and sends them all in one
``SetParameters`` request over the node's service (each parameter is judged on its own). Every
one must come back rejected with a reason, and leave the parameter's value and the node's
working config as they were. Inconsistent combinations (valid one by one, invalid together) go
through ``SetParametersAtomically``: rejected as a whole, nothing applied.

Then the atomicity of accepted changes: one ``SetParametersAtomically`` request reaches a node
as one config (plant_sim: across its simulator and model rows, under the loop's lock), and a
force controller retuned many times (200 in the suite, 1000 in the bench: ``tests/volume.py``)
while it answers samples never computes a cycle with half a change.
"""

from __future__ import annotations

import math
from typing import Any

import pytest
import rclpy
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from hydraulic_common.core.topics import ACTUATOR_STATE, VALVE_COMMAND
from hydraulic_common.parameters import ParameterSpec
from hydraulic_controllers.crane_controller_node import CraneControllerNode
from hydraulic_controllers.force_controller_node import ForceControllerNode
from hydraulic_controllers.pwm_force_controller_node import PwmForceControllerNode
from hydraulic_controllers.stewart_controller_node import StewartControllerNode
from hydraulic_recording.bag_recorder_node import BagRecorderNode
from hydraulic_identification.crane_excitation_node import CraneExcitationNode
from hydraulic_identification.identifier_node import IdentifierNode
from hydraulic_interfaces.msg import ActuatorState, ValveCommand
from hydraulic_plant_sim.plant_sim_node import PlantSimNode
from hydraulic_plant_sim.plants import PLANTS
from sim_clock import SIM_TIME, SimClock
from volume import volume
from stewart_observer.pose_observer_node import PoseObserverNode

_NOT_A_NUMBER = 'not a number'


def bad_values(spec: ParameterSpec) -> list[tuple[Any, str]]:
    """(value, why) requests that must be refused for this row."""
    default = spec.default
    if spec.read_only:
        changed = (not default if isinstance(default, bool)
                   else default + 1 if isinstance(default, (int, float))
                   else [] if isinstance(default, list) else default + '_changed')
        return [(changed, 'read-only'), (default, 'read-only (even the same value)')]
    if isinstance(default, bool):
        return [(1, 'int for bool'), ('true', 'str for bool')]
    if isinstance(default, str):
        out = [(3, 'int for str'), ([default], 'list for str')]
        if spec.choices:
            out.append(('bogus_choice', 'unknown choice'))
        return out
    if isinstance(default, list):
        out = [(_NOT_A_NUMBER, 'str for list')]
        if default and isinstance(default[0], float):
            out.append(([math.nan] * len(default), 'NaN entries'))
            out.append(([math.inf] * len(default), 'infinite entries'))
        return out
    if isinstance(default, int):
        out = [(float(default) + 0.5, 'float for int'), (_NOT_A_NUMBER, 'str for int')]
        if spec.min_value is not None:
            out.append((int(spec.min_value) - 1, 'below range'))
        if spec.max_value is not None:
            out.append((int(spec.max_value) + 1, 'above range'))
        return out
    out = [(_NOT_A_NUMBER, 'str for float'), (int(default) if default == int(default) else 1,
                                              'int for float'), (math.nan, 'NaN')]
    if spec.min_value is not None:
        out.append((spec.min_value - max(abs(spec.min_value), 1.0), 'below range'))
        out.append((-math.inf, '-inf'))
    if spec.max_value is not None:
        out.append((spec.max_value + max(abs(spec.max_value), 1.0), 'above range'))
        out.append((math.inf, '+inf'))
    return out


def _recorder(context, tmp_path):
    return BagRecorderNode(context=context, parameter_overrides=[
        Parameter('output_path', value=str(tmp_path / 'bag')),
        Parameter('topics', value=['parameter_matrix_topic_that_never_exists'])])


NODES = {
    **{f'plant_sim-{model}': (lambda context, _tmp, model=model: PlantSimNode(
        context=context, parameter_overrides=[Parameter('model', value=model),
                                              Parameter('mode', value='lockstep')]))
       for model in PLANTS},
    'force_controller': lambda context, _tmp: ForceControllerNode(context=context),
    'pwm_force_controller': lambda context, _tmp: PwmForceControllerNode(context=context),
    'crane_controller': lambda context, _tmp: CraneControllerNode(context=context),
    'stewart_controller': lambda context, _tmp: StewartControllerNode(context=context),
    'pose_observer': lambda context, _tmp: PoseObserverNode(context=context),
    'crane_excitation': lambda context, _tmp: CraneExcitationNode(context=context),
    'identifier': lambda context, _tmp: IdentifierNode(context=context),
    'bag_recorder': _recorder,
}


def _working_config(node) -> tuple:
    """What the node computes with; an applied change replaces at least one of these."""
    if isinstance(node, PlantSimNode):
        return (node._sim, node._pending_model_config, node._schedule.timeout_s)
    return (getattr(node, '_config', None),)


def _table_of(node):
    """The rows the node declared from its table(s)."""
    from hydraulic_plant_sim.plant_sim_node import SIM_PARAMETERS
    if isinstance(node, PlantSimNode):
        return list(SIM_PARAMETERS) + list(node._plant.parameters)
    module = __import__(type(node).__module__, fromlist=['_'])
    tables = [value for name, value in vars(module).items() if name.endswith('_PARAMETERS')]
    assert len(tables) == 1, f'{type(node).__name__}: expected one table, got {len(tables)}'
    return list(tables[0])


class _Remote:
    def __init__(self, node, context, executor, spin_until) -> None:
        self.node = node
        self.client_node = rclpy.create_node('parameter_matrix_client', context=context)
        self.client = AsyncParameterClient(self.client_node, node.get_fully_qualified_name())
        executor.add_node(node)
        executor.add_node(self.client_node)
        self.spin_until = spin_until
        assert self.client.wait_for_services(timeout_sec=10.0)

    def call(self, future):
        assert self.spin_until(future.done, timeout_s=30.0), 'parameter service did not answer'
        return future.result()


@pytest.fixture
def remote(request, ros_context, ros_executor, spin_until, tmp_path):
    made = []

    def make(name: str) -> _Remote:
        node = NODES[name](ros_context, tmp_path)
        made.append(_Remote(node, ros_context, ros_executor, spin_until))
        return made[-1]

    yield make
    for each in made:
        if hasattr(each.node, 'on_shutdown') and isinstance(each.node, PlantSimNode):
            each.node.on_shutdown()
        for node in (each.client_node, each.node):
            ros_executor.remove_node(node)
            node.destroy_node()


@pytest.mark.parametrize('name', list(NODES))
def test_every_bad_request_from_the_table_is_rejected_and_changes_nothing(remote, name):
    peer = remote(name)
    node = peer.node
    rows = _table_of(node)
    requests = [(spec, value, why) for spec in rows for value, why in bad_values(spec)]
    assert len(requests) >= 2 * len(rows)
    before_values = {spec.name: node.get_parameter(spec.name).value for spec in rows}
    before_config = _working_config(node)
    results = peer.call(peer.client.set_parameters(
        [Parameter(spec.name, value=value) for spec, value, _why in requests])).results
    accepted = [f'{spec.name} = {value!r} ({why})'
                for (spec, value, why), result in zip(requests, results) if result.successful]
    assert not accepted, f'{name} accepted: {accepted}'
    assert all(result.reason for result in results)
    assert {spec.name: node.get_parameter(spec.name).value for spec in rows} == before_values
    assert all(now is then for now, then in zip(_working_config(node), before_config))
    print(f'{name}: {len(requests)} bad requests over {len(rows)} parameters, all rejected')


INCONSISTENT = [
    # (node, values valid one by one but not together, words the reason must contain)
    ('force_controller', {'controller_poles_rad_s': [-800.0] * 3, 'costate_pole_rad_s': -800.0,
                          'delay_compensation': False}, ['unstable']),
    ('force_controller', {'sample_rate_hz': 5000.0, 'command_delay_s': 0.001},
     ['command_delay_s']),
    ('crane_excitation', {'amplitude': 0.8, 'offset': 0.5}, ['exceeds']),
    ('crane_controller', {'tuning': 'phase_margin', 'dead_time_s': 0.0}, ['dead_time']),
]


@pytest.mark.parametrize('name, values, words', INCONSISTENT,
                         ids=[f'{n}-{"-".join(v)}' for n, v, _ in INCONSISTENT])
def test_inconsistent_combination_is_refused_as_a_whole(remote, name, values, words):
    peer = remote(name)
    node = peer.node
    before_values = {key: node.get_parameter(key).value for key in values}
    before_config = _working_config(node)
    result = peer.call(peer.client.set_parameters_atomically(
        [Parameter(key, value=value) for key, value in values.items()])).result
    assert not result.successful
    assert all(word in result.reason for word in words), result.reason
    assert {key: node.get_parameter(key).value for key in values} == before_values
    assert all(now is then for now, then in zip(_working_config(node), before_config))


class _RecordingPlant(PlantSimNode):
    """plant_sim noting every config it applies."""

    def __init__(self, **kwargs) -> None:
        self.applied = []
        super().__init__(**kwargs)

    def _apply_configs(self, configs, changed) -> None:
        self.applied.append((configs, changed))
        super()._apply_configs(configs, changed)


def test_plant_atomic_request_across_simulator_and_model_rows_is_one_apply(
        ros_context, ros_executor, spin_until):
    node = _RecordingPlant(context=ros_context,
                           parameter_overrides=[Parameter('mode', value='lockstep')])
    peer = _Remote(node, ros_context, ros_executor, spin_until)
    try:
        result = peer.call(peer.client.set_parameters_atomically([
            Parameter('command_timeout_s', value=0.05),
            Parameter('supply_pressure_pa', value=100e5)])).result
        assert result.successful, result.reason
        assert len(node.applied) == 1
        (sim, model), changed = node.applied[0]
        assert changed == {'command_timeout_s', 'supply_pressure_pa'}
        assert sim.command_timeout_s == 0.05 and model.params.supply_pressure_pa == 100e5
        # Taken together under the loop's lock: the simulator config now, the model config
        # at the next step boundary.
        assert node._sim is sim and node._pending_model_config is model
        assert node._schedule.timeout_s == 0.05
    finally:
        node.on_shutdown()
        for each in (peer.client_node, node):
            ros_executor.remove_node(each)
            each.destroy_node()


# --- no cycle sees half a change --------------------------------------------------------------

QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                 reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)
PAIRS = [(500.0, 1e-5), (300.0, 2e-5)]   # (reference_force_n, proportional_gain_a_per_n)
CHANGES = volume(200, 1000)


def test_atomic_retunings_while_running_never_mix_old_and_new(
        ros_context, ros_executor, spin_until):
    # Force 0 N measured: a cycle computes Kp * reference: 5e-3 A or 6e-3 A for the two pairs,
    # 3e-3 A or 1e-2 A for a half-applied change.
    # The sensor watchdog is not under test: a loaded machine must not make it send its zero.
    controller = ForceControllerNode(context=ros_context, parameter_overrides=[
        SIM_TIME, Parameter('sensor_timeout_s', value=60.0),
        Parameter('sensor_wall_timeout_s', value=600.0),
        Parameter('reference_force_n', value=PAIRS[0][0]),
        Parameter('proportional_gain_a_per_n', value=PAIRS[0][1])])
    peer = rclpy.create_node('retuner', context=ros_context)
    commands: list[ValveCommand] = []
    sample_pub = peer.create_publisher(ActuatorState, ACTUATOR_STATE, QOS)
    peer.create_subscription(ValveCommand, VALVE_COMMAND, commands.append, QOS)
    clock = SimClock(peer, spin_until)
    clock.watched.append(controller)
    client = AsyncParameterClient(peer, 'force_controller')
    for node in (controller, peer):
        ros_executor.add_node(node)
    try:
        assert client.wait_for_services(timeout_sec=10.0)
        assert spin_until(lambda: sample_pub.get_subscription_count() >= 1)
        allowed = {round(r * kp, 15) for r, kp in PAIRS}
        pending = []
        for change in range(CHANGES):
            reference, gain = PAIRS[(change + 1) % 2]
            # The request and the samples are in flight together: the executor interleaves
            # the parameter service and the sample callbacks as they come.
            pending.append(client.set_parameters_atomically([
                Parameter('reference_force_n', value=reference),
                Parameter('proportional_gain_a_per_n', value=gain)]))
            for _ in range(2):
                sequence = len(commands) + 1
                clock.advance(sequence * 1e-3)
                sample_pub.publish(ActuatorState(sequence=sequence, force=0.0,
                                                 header=_stamp(sequence * 1e-3)))
                assert spin_until(lambda: len(commands) >= sequence)
        assert spin_until(lambda: all(f.done() for f in pending), timeout_s=60.0)
        assert all(f.result().result.successful for f in pending)
        seen = [round(c.current[0], 15) for c in commands]
        mixed = [value for value in seen if value not in allowed]
        assert not mixed, f'{len(mixed)} cycles saw half a change: {sorted(set(mixed))}'
        assert {round(r * kp, 15) for r, kp in PAIRS} <= set(seen)   # both pairs were used
        print(f'{CHANGES} atomic retunings, {len(seen)} cycles, 0 mixed')
    finally:
        for node in (peer, controller):
            ros_executor.remove_node(node)
            node.destroy_node()


def _stamp(seconds: float):
    from std_msgs.msg import Header

    from hydraulic_common.conversions import seconds_to_stamp
    header = Header()
    seconds_to_stamp(seconds, header.stamp)
    return header
