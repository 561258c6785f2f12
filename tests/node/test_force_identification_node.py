"""Identifier -> force_controller: ~/identify_force identifies a bag and pushes the model into
a running controller in one atomic parameter set; the controller redesigns all five
strategies, shows the model on its latched ~/design, and refuses a bad set whole."""

from __future__ import annotations

import threading

import pytest
import rclpy
from force_experiments import excite, write_force_bag
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from hydraulic_controllers.core.conrad_jensen_force import ForceControlSpec, design_force_control
from hydraulic_controllers.force_controller_node import (DESIGN_MODEL_FIELDS,
                                                         ForceControllerNode, design_model)
from hydraulic_identification.identifier_node import IdentifierNode
from hydraulic_interfaces.msg import ActuatorState, ForceActuatorModel, ForceControllerDesign
from hydraulic_interfaces.srv import IdentifyForceModel
from hydraulic_models.conrad_jensen import ConradJensenParameters

LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
PAPER = ConradJensenParameters()


def test_the_identifier_pushes_the_controller_parameters_the_controller_declares():
    # One mapping serves both (hydraulic_models.conrad_jensen): every name it pushes must be
    # a parameter of the controller's table.
    assert set(DESIGN_MODEL_FIELDS) <= set(ForceControllerNode.parameters.by_name)


def test_default_design_model_is_the_papers_constants_exactly():
    values = {spec.name: spec.default for spec in ForceControllerNode.parameters}
    assert design_model(values) == PAPER


@pytest.fixture(scope='module')
def force_bag(tmp_path_factory):
    path = tmp_path_factory.mktemp('identifier') / 'force_excitation'
    write_force_bag(path, excite())
    return path


@pytest.fixture
def graph(ros_context, ros_executor, spin_until):
    """identifier + client in ros_executor; the controller in an executor of its own (as its
    own process would be: the identifier waits for its answer inside a service call)."""
    controller = ForceControllerNode(context=ros_context)
    controller_executor = SingleThreadedExecutor(context=ros_context)
    controller_executor.add_node(controller)
    stop = threading.Event()

    def spin():
        while not stop.is_set():
            controller_executor.spin_once(timeout_sec=0.01)

    thread = threading.Thread(target=spin, daemon=True)
    thread.start()
    identifier = IdentifierNode(context=ros_context, parameter_overrides=[
        Parameter('force_controller_node', value='/force_controller')])
    client_node = rclpy.create_node('force_identifier_client', context=ros_context)
    client = client_node.create_client(IdentifyForceModel, '/identifier/identify_force')
    designs: list[ForceControllerDesign] = []
    models: list[ForceActuatorModel] = []
    client_node.create_subscription(ForceControllerDesign, '/force_controller/design',
                                    designs.append, LATCHED)
    client_node.create_subscription(ForceActuatorModel, '/identifier/force_model',
                                    models.append, LATCHED)
    for node in (identifier, client_node):
        ros_executor.add_node(node)

    def call(**fields):
        assert spin_until(client.service_is_ready)
        future = client.call_async(IdentifyForceModel.Request(**fields))
        assert spin_until(future.done, timeout_s=60.0)
        return future.result()

    yield call, controller, designs, models
    stop.set()
    thread.join()
    identifier.on_shutdown()
    for node in (identifier, client_node):
        ros_executor.remove_node(node)
        node.destroy_node()
    controller_executor.remove_node(controller)
    controller.destroy_node()
    controller_executor.shutdown(timeout_sec=1.0)


def test_identify_force_with_apply_pushes_and_the_design_topic_shows_it(graph, force_bag,
                                                                         spin_until):
    call, controller, designs, models = graph
    assert spin_until(lambda: designs) and designs[-1].model_source == 'paper'
    paper_costate_gain = designs[-1].costate_gain
    answer = call(bag_path=str(force_bag), apply=True)
    assert answer.success, answer.message
    assert 'pushed into /force_controller' in answer.message
    model = answer.model
    assert model.adequate and model.verdict == 'adequate'
    assert model.valve_time_constant_1 == pytest.approx(PAPER.valve_time_constant_1_s, rel=0.1)
    assert model.pressure_time_constant == pytest.approx(PAPER.pressure_time_constant_s,
                                                         rel=0.1)
    assert model.total_leakage == pytest.approx(PAPER.total_leakage_m3_per_s_pa, rel=0.1)
    assert model.pressure_time_constant_stderr > 0.0
    assert spin_until(lambda: models) and models[-1].dead_time == model.dead_time
    assert spin_until(lambda: designs[-1].model_source == 'parameters')
    design = designs[-1]
    assert list(design.model_valve_time_constants) == [model.valve_time_constant_1,
                                                       model.valve_time_constant_2]
    assert design.model_pressure_time_constant == model.pressure_time_constant
    assert design.model_total_leakage == model.total_leakage
    assert design.costate_gain != paper_costate_gain
    # The controller's law runs on the pushed design, all of it.
    params = controller._config.design.spec.params
    assert params.valve_time_constant_1_s == model.valve_time_constant_1
    assert params.flow_gain_coefficient == model.flow_gain_coefficient
    assert controller._controller.design is controller._config.design


def test_identify_force_failures_are_answers_with_the_reason(graph, tmp_path):
    call, controller, designs, _models = graph
    before = controller._config.design
    for fields, words in (({'bag_path': str(tmp_path / 'none')}, 'no such bag'),
                          ({'bag_path': str(tmp_path), 'state_topic': '/x'}, 'not a rosbag2')):
        answer = call(**fields, apply=True)
        assert not answer.success and words in answer.message
    assert controller._config.design is before


def test_a_push_takes_effect_whole_between_two_cycles_or_not_at_all(ros_context):
    node = ForceControllerNode(context=ros_context, parameter_overrides=[
        Parameter('strategy', value='state_feedback_integral'),
        Parameter('reference_force_n', value=500.0)])
    try:
        sample = ActuatorState(force=400.0)
        node.compute(sample, 0.0)
        before = node._controller.design
        truth = ConradJensenParameters(valve_time_constant_1_s=6.5e-3,
                                       pressure_time_constant_s=9e-3,
                                       total_leakage_m3_per_s_pa=4e-12)
        pushed = {name: float(getattr(truth, field))
                  for name, field in DESIGN_MODEL_FIELDS.items()}
        # One value out of range: the whole set is refused and the design kept.
        bad = {**pushed, 'model_pressure_time_constant_s': 5.0}
        result = node.set_parameters_atomically([Parameter(k, value=v) for k, v in bad.items()])
        assert not result.successful and 'model_pressure_time_constant_s' in result.reason
        assert node._controller.design is before
        assert node.get_parameter('model_valve_time_constant_1_s').value == \
            PAPER.valve_time_constant_1_s
        result = node.set_parameters_atomically(
            [Parameter(k, value=v) for k, v in pushed.items()])
        assert result.successful, result.reason
        node.compute(sample, 1e-3)          # the next cycle runs the new design, whole
        design = node._controller.design
        assert design is not before and design.spec.params == truth
        expected = design_force_control(ForceControlSpec(params=truth))
        assert list(design.costate_state_gain) == list(expected.costate_state_gain)
        assert design.costate_gain == expected.costate_gain
        assert design.feedforward_gain == expected.feedforward_gain
    finally:
        node.destroy_node()
