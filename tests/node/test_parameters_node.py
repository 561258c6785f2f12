"""Parameter behaviour of plant_sim, force_controller and bag_recorder, through their services.

Each test runs the node under test and a client node in one fresh Context; requests go over
``/<node>/set_parameters`` and ``/<node>/set_parameters_atomically`` as ``ros2 param set``
sends them. A rejected change must come back with a reason, leave the parameter's value and
the node's config untouched; an accepted one must reach the config the node works with.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

import numpy as np
import pytest
import rclpy
from rclpy.exceptions import ParameterException
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient

from hydraulic_common.node_runtime import run_node
from hydraulic_controllers.force_controller_node import ForceControllerNode
from hydraulic_recording.bag_recorder_node import BagRecorderNode
from hydraulic_plant_sim.plant_sim_node import PlantSimNode


def _config_of(node) -> tuple:
    """The config objects the node works with (replaced only by an applied change)."""
    if isinstance(node, PlantSimNode):
        return (node._sim, node._pending_model_config, node._schedule.timeout_s)
    if isinstance(node, ForceControllerNode):
        return (node._config, node._controller.force_feedback.config, node._reference_n)
    return (node._config,)


def _same(config: tuple, before: tuple) -> bool:
    return all(now is then or now == then for now, then in zip(config, before))


@dataclass
class Remote:
    """A node under test and a parameter client talking to it over its services."""

    node: Any
    client: AsyncParameterClient
    spin_until: Callable[..., bool]

    def _call(self, future):
        assert self.spin_until(future.done), 'parameter service did not answer'
        return future.result()

    def set(self, **values) -> list:
        """SetParameters: one result per parameter."""
        parameters = [Parameter(name, value=value) for name, value in values.items()]
        return list(self._call(self.client.set_parameters(parameters)).results)

    def set_atomically(self, **values):
        parameters = [Parameter(name, value=value) for name, value in values.items()]
        return self._call(self.client.set_parameters_atomically(parameters)).result

    def value(self, name: str) -> Any:
        return self.node.get_parameter(name).value


def _make_remote(node, ros_context, ros_executor, spin_until):
    client_node = rclpy.create_node('parameter_test_client', context=ros_context)
    client = AsyncParameterClient(client_node, node.get_fully_qualified_name())
    ros_executor.add_node(node)
    ros_executor.add_node(client_node)
    assert client.wait_for_services(timeout_sec=10.0), 'parameter services never appeared'
    return client_node, Remote(node, client, spin_until)


def _teardown(node, client_node, ros_executor) -> None:
    node.on_shutdown()
    for each in (client_node, node):
        ros_executor.remove_node(each)
        each.destroy_node()


@pytest.fixture
def plant(ros_context, ros_executor, spin_until):
    # Lockstep: the loop waits for a controller and a subscriber that never come, so the
    # simulation never steps and the test sees the parameters alone.
    node = PlantSimNode(context=ros_context,
                        parameter_overrides=[Parameter('mode', value='lockstep')])
    client_node, remote = _make_remote(node, ros_context, ros_executor, spin_until)
    yield remote
    _teardown(node, client_node, ros_executor)


@pytest.fixture
def controller(ros_context, ros_executor, spin_until):
    node = ForceControllerNode(context=ros_context)
    client_node, remote = _make_remote(node, ros_context, ros_executor, spin_until)
    yield remote
    _teardown(node, client_node, ros_executor)


@pytest.fixture
def recorder(ros_context, ros_executor, spin_until, tmp_path: Path):
    node = BagRecorderNode(context=ros_context, parameter_overrides=[
        Parameter('output_path', value=str(tmp_path / 'bag')),
        Parameter('topics', value=['parameter_test_topic_that_never_exists'])])
    client_node, remote = _make_remote(node, ros_context, ros_executor, spin_until)
    yield remote
    _teardown(node, client_node, ros_executor)


# --- rejections -----------------------------------------------------------------------------

REJECTED = [
    # (node fixture, parameter, bad value, words the reason must contain)
    ('plant', 'command_timeout_s', 100.0, ['command_timeout_s', 'range']),
    ('plant', 'command_timeout_s', 0.0, ['command_timeout_s', 'range']),
    ('plant', 'command_timeout_s', math.nan, ['command_timeout_s', 'range']),
    ('plant', 'command_timeout_s', 'fast', ['type']),
    ('plant', 'command_timeout_s', 1, ['type']),  # an integer for a double
    ('plant', 'lockstep_wait_for_subscribers', 2.5, ['type']),
    ('plant', 'lockstep_wait_for_subscribers', 101, ['lockstep_wait_for_subscribers', 'range']),
    ('plant', 'sample_rate_hz', 500.0, ['read-only', 'sample_rate_hz']),
    ('plant', 'mode', 'realtime', ['read-only', 'mode']),
    ('plant', 'model', 'bogus', ['read-only', 'model']),
    ('plant', 'supply_pressure_pa', 10e5, ['supply_pressure_pa', 'range']),
    ('plant', 'max_substep_s', math.inf, ['max_substep_s', 'range']),
    ('plant', 'disturbance_enabled', 1, ['type']),
    ('controller', 'strategy', 'bogus', ['strategy', 'bogus', 'force_feedback']),
    ('controller', 'strategy', 3.0, ['type']),
    ('controller', 'proportional_gain_a_per_n', 2e-3, ['proportional_gain_a_per_n', 'range']),
    ('controller', 'proportional_gain_a_per_n', -1e-7, ['proportional_gain_a_per_n', 'range']),
    ('controller', 'proportional_gain_a_per_n', 'big', ['type']),
    ('controller', 'current_limit_a', math.nan, ['current_limit_a', 'range']),
    ('controller', 'current_limit_a', 0.0, ['current_limit_a', 'range']),
    ('controller', 'reference_force_n', math.inf, ['reference_force_n', 'range']),
    ('controller', 'working_force_n', True, ['type']),
    ('controller', 'controller_poles_rad_s', [-500.0, -500.0, 100.0],
     ['controller_poles', '100', 'stable']),
    ('controller', 'controller_poles_rad_s', [-500.0, -500.0],
     ['controller_poles', '3']),
    ('controller', 'controller_poles_rad_s', [-900.0, -500.0, -500.0],
     ['controller_poles', '-900', 'limit']),
    ('controller', 'observer_poles_rad_s', [-1000.0, math.nan, -1000.0], ['observer_poles']),
    ('controller', 'command_delay_s', 0.002, ['command_delay_s']),
    ('controller', 'feedforward_model', 'magic',
     ['feedforward_model', 'linear', 'linear_no_load', 'orifice']),
    ('recorder', 'missing_topic_report_s', 0.01, ['missing_topic_report_s', 'range']),
    ('recorder', 'missing_topic_report_s', math.nan, ['missing_topic_report_s', 'range']),
    ('recorder', 'missing_topic_report_s', 'often', ['type']),
    ('recorder', 'storage', 'sqlite3', ['read-only', 'storage']),
    ('recorder', 'storage', 'bogus', ['read-only', 'storage']),
    ('recorder', 'output_path', '/tmp/elsewhere', ['read-only', 'output_path']),
    ('recorder', 'topics', ['a', 'b'], ['read-only', 'topics']),
]


@pytest.mark.parametrize('which, name, value, words', REJECTED,
                         ids=[f'{w}-{n}-{v!r}' for w, n, v, _ in REJECTED])
def test_bad_value_is_rejected_with_a_reason_and_the_old_value_kept(request, which, name, value,
                                                                    words) -> None:
    remote = request.getfixturevalue(which)
    before_value = remote.value(name)
    before_config = _config_of(remote.node)
    [result] = remote.set(**{name: value})
    assert not result.successful
    assert result.reason
    assert all(word.lower() in result.reason.lower() for word in words), result.reason
    assert remote.value(name) == before_value
    assert _same(_config_of(remote.node), before_config)


def test_parameters_the_node_does_not_declare_are_refused(controller) -> None:
    [result] = controller.set(no_such_parameter=1.0)
    assert not result.successful
    assert not controller.node.has_parameter('no_such_parameter')


# --- accepted changes -----------------------------------------------------------------------

def test_plant_watchdog_timeout_change_reaches_config_and_schedule(plant) -> None:
    [result] = plant.set(command_timeout_s=0.05)
    assert result.successful, result.reason
    assert plant.value('command_timeout_s') == 0.05
    assert plant.node._sim.command_timeout_s == 0.05
    assert plant.node._schedule.timeout_s == 0.05


def test_plant_model_parameter_change_is_handed_to_the_simulation_loop(plant) -> None:
    results = plant.set(supply_pressure_pa=100e5, transport_delay_s=0.0)
    assert all(result.successful for result in results), [r.reason for r in results]
    pending = plant.node._pending_model_config
    assert pending is not None
    assert pending.params.supply_pressure_pa == 100e5
    assert pending.params.transport_delay_s == 0.0


def test_controller_gain_change_is_applied_to_the_running_controller(controller) -> None:
    node = controller.node
    results = controller.set(proportional_gain_a_per_n=5e-7, integral_gain_a_per_n_s=1e-6,
                             current_limit_a=0.01)
    assert all(result.successful for result in results), [r.reason for r in results]
    feedback = node._controller.force_feedback.config
    assert (feedback.proportional_gain_a_per_n, feedback.integral_gain_a_per_n_s,
            feedback.current_limit_a) == (5e-7, 1e-6, 0.01)
    assert node._config.feedback == feedback
    # ... and it is the law the controller now computes: 5e-7 A/N * 1e4 N plus one sample
    # (1 ms) of the integral 1e-6 A/(N s) * 1e4 N; then clamped at 0.01 A.
    assert node._controller.update(1e4, 0.0, 0.0) == pytest.approx(5e-3 + 1e-5, rel=1e-12)
    assert node._controller.update(1e5, 0.0, 0.0) == 0.01


def test_controller_reference_parameter_change_becomes_the_reference(controller) -> None:
    [result] = controller.set(reference_force_n=250.0)
    assert result.successful, result.reason
    assert controller.node._reference_n == 250.0


def test_controller_accepts_its_one_known_strategy(controller) -> None:
    [result] = controller.set(strategy='force_feedback')
    assert result.successful, result.reason
    assert controller.node._config.strategy == 'force_feedback'


def test_recorder_report_interval_change_reaches_its_config(recorder) -> None:
    [result] = recorder.set(missing_topic_report_s=1.0)
    assert result.successful, result.reason
    assert recorder.node._config.missing_topic_report_s == 1.0


def test_set_parameters_judges_each_parameter_on_its_own(controller) -> None:
    good, bad = controller.set(proportional_gain_a_per_n=5e-7, strategy='bogus')
    assert good.successful and not bad.successful and bad.reason
    assert controller.value('proportional_gain_a_per_n') == 5e-7
    assert controller.value('strategy') == 'force_feedback'


# --- atomic requests ------------------------------------------------------------------------

ATOMIC = [
    ('plant', {'command_timeout_s': 0.05, 'sample_rate_hz': 500.0}),
    ('plant', {'command_timeout_s': 0.05, 'supply_pressure_pa': 10e5}),   # across both tables
    ('plant', {'supply_pressure_pa': 100e5, 'command_timeout_s': math.nan}),
    ('controller', {'proportional_gain_a_per_n': 5e-7, 'strategy': 'bogus'}),
    ('controller', {'reference_force_n': 250.0, 'current_limit_a': 'high'}),
    ('recorder', {'missing_topic_report_s': 1.0, 'storage': 'sqlite3'}),
]


@pytest.mark.parametrize('which, values', ATOMIC,
                         ids=[f'{w}-{"-".join(v)}' for w, v in ATOMIC])
def test_atomic_request_with_one_bad_value_changes_nothing(request, which, values) -> None:
    remote = request.getfixturevalue(which)
    before_values = {name: remote.value(name) for name in values}
    before_config = _config_of(remote.node)
    result = remote.set_atomically(**values)
    assert not result.successful
    assert result.reason
    assert {name: remote.value(name) for name in values} == before_values
    assert _same(_config_of(remote.node), before_config)


def test_atomic_request_of_good_values_applies_them_together(controller) -> None:
    result = controller.set_atomically(proportional_gain_a_per_n=5e-7, current_limit_a=0.01)
    assert result.successful, result.reason
    feedback = controller.node._controller.force_feedback.config
    assert (feedback.proportional_gain_a_per_n, feedback.current_limit_a) == (5e-7, 0.01)


# --- start-up values ------------------------------------------------------------------------

def _raises_naming(factory: Callable[[], Any], name: str) -> None:
    with pytest.raises((ValueError, ParameterException)) as caught:
        factory()
    assert name in str(caught.value)


@pytest.mark.parametrize('name, value', [('mode', 'bogus'), ('model', 'bogus'),
                                         ('command_timeout_s', 100.0),
                                         ('sample_rate_hz', 'fast')])
def test_plant_refuses_to_start_with_a_bad_start_up_value(ros_context, name, value) -> None:
    _raises_naming(lambda: PlantSimNode(context=ros_context,
                                        parameter_overrides=[Parameter(name, value=value)]),
                   name)


@pytest.mark.parametrize('name, value', [('strategy', 'bogus'), ('current_limit_a', 5.0),
                                         ('current_limit_a', 1)])
def test_controller_refuses_to_start_with_a_bad_start_up_value(ros_context, name, value) -> None:
    _raises_naming(lambda: ForceControllerNode(
        context=ros_context, parameter_overrides=[Parameter(name, value=value)]), name)


@pytest.mark.parametrize('name, value', [('storage', 'bogus'), ('topics', ['']),
                                         ('missing_topic_report_s', 0.0)])
def test_recorder_refuses_to_start_with_a_bad_value_and_creates_no_bag(ros_context, tmp_path,
                                                                       name, value) -> None:
    bag = tmp_path / 'bag'
    _raises_naming(lambda: BagRecorderNode(context=ros_context, parameter_overrides=[
        Parameter('output_path', value=str(bag)), Parameter(name, value=value)]), name)
    assert not bag.exists()


def test_recorder_start_up_storage_choice_is_used(ros_context, tmp_path) -> None:
    bag = tmp_path / 'bag'
    node = BagRecorderNode(context=ros_context, parameter_overrides=[
        Parameter('output_path', value=str(bag)), Parameter('storage', value='sqlite3'),
        Parameter('topics', value=['parameter_test_topic_that_never_exists'])])
    try:
        assert node._sink.storage == 'sqlite3'
        assert node._config.topics == ('parameter_test_topic_that_never_exists',)
    finally:
        node.on_shutdown()
        node.destroy_node()
    assert (bag / 'metadata.yaml').is_file()


_STARTUP_FAILURES = [
    pytest.param('strategy', 'bogus', id='unknown-choice'),
    pytest.param('current_limit_a', 5.0, id='out-of-range'),
    pytest.param('current_limit_a', 1, id='integer-for-double'),
]


@pytest.mark.parametrize('name, value', _STARTUP_FAILURES)
def test_run_node_reports_a_bad_start_up_value_with_exit_code_2(ros_domain_id, capfd, name,
                                                                value) -> None:
    # run_node owns rclpy's default context for its run and shuts it down again.
    def factory():
        return ForceControllerNode(parameter_overrides=[Parameter(name, value=value)])

    assert run_node(factory, args=[]) == 2
    assert name in capfd.readouterr().err


# --- the force controller's design, read back over ROS -----------------------------------------

def _latest_design(remote, ros_context):
    from hydraulic_common.qos import LATCHED_QOS
    from hydraulic_interfaces.msg import ForceControllerDesign

    listener = rclpy.create_node('design_listener', context=ros_context)
    received = []
    listener.create_subscription(ForceControllerDesign, '/force_controller/design',
                                 received.append, LATCHED_QOS)
    executor = rclpy.executors.SingleThreadedExecutor(context=ros_context)
    executor.add_node(listener)
    try:
        deadline_spins = 200
        while not received and deadline_spins:
            executor.spin_once(timeout_sec=0.05)
            remote.spin_until(lambda: True, timeout_s=0.0)
            deadline_spins -= 1
        return received[-1] if received else None
    finally:
        executor.remove_node(listener)
        listener.destroy_node()


def test_computed_gains_are_published_latched_and_follow_a_pole_change(controller, ros_context):
    from hydraulic_controllers.core.conrad_jensen_force import (ForceControlSpec,
                                                                design_force_control)

    design = _latest_design(controller, ros_context)
    assert design is not None, 'no latched ~/design message'
    expected = design_force_control(ForceControlSpec())
    np.testing.assert_allclose(design.state_gain, expected.state_gain, rtol=1e-12)
    assert design.costate_gain == pytest.approx(expected.costate_gain, rel=1e-12)
    assert list(design.controller_poles) == [-500.0] * 3
    results = controller.set(controller_poles_rad_s=[-600.0, -600.0, -600.0],
                             strategy='state_feedback_integral')
    assert all(result.successful for result in results), [r.reason for r in results]
    redesigned = _latest_design(controller, ros_context)
    assert list(redesigned.controller_poles) == [-600.0] * 3
    assert redesigned.strategy == 'state_feedback_integral'
    faster = design_force_control(ForceControlSpec(controller_poles_rad_s=(-600.0,) * 3))
    np.testing.assert_allclose(redesigned.costate_state_gain, faster.costate_state_gain,
                               rtol=1e-12)
    assert max(redesigned.closed_loop_eigenvalue_magnitudes) < 1.0


def test_a_pole_request_that_would_destabilise_the_loop_changes_nothing(controller):
    assert controller.set(controller_poles_rad_s=[-800.0] * 3, costate_pole_rad_s=-800.0)
    before = controller.node._config
    [result] = controller.set(delay_compensation=False)
    assert not result.successful and 'unstable' in result.reason
    assert controller.node._config is before
    assert controller.value('delay_compensation') is True
