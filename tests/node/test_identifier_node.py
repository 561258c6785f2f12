"""identifier in-process: the service answers with a model, or with the reason it cannot."""

from __future__ import annotations

import pytest
import rclpy
from crane_experiments import write_crane_bag
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from hydraulic_identification.identifier_node import IdentifierNode
from hydraulic_interfaces.msg import MinimalModel
from hydraulic_interfaces.srv import IdentifyMinimalModel
from hydraulic_plant_sim.core.crane_joint import CraneJointConfig

LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)


@pytest.fixture(scope='module')
def bag(tmp_path_factory):
    path = tmp_path_factory.mktemp('identifier') / 'excitation'
    write_crane_bag(path, CraneJointConfig(), 0.2, 0.9, 6.0)
    return path


#: +-5 % direction-dependent gain: the minimal model converges but does not explain it; the
#: extended model does.
DIRECTION_DEPENDENT = CraneJointConfig(no_load_gain_m_per_s=0.95 * 0.040,
                                       area_ratio=0.95 / 1.05)


@pytest.fixture(scope='module')
def asymmetric_bag(tmp_path_factory):
    path = tmp_path_factory.mktemp('identifier') / 'asymmetric'
    write_crane_bag(path, DIRECTION_DEPENDENT, 0.2, 0.8, 25.0)
    return path


@pytest.fixture(scope='module')
def inadequate_bag(tmp_path_factory):
    # The loader-crane preset (friction, stiction, single rod, load-dependent gain): neither
    # model explains it (the extended one still leaves the friction's lost motion).
    path = tmp_path_factory.mktemp('identifier') / 'loader_crane'
    write_crane_bag(path, CraneJointConfig.loader_crane(), 0.2, 0.8, 25.0)
    return path


@pytest.fixture
def identifier(ros_context, ros_executor, spin_until):
    node = IdentifierNode(context=ros_context,
                          parameter_overrides=[Parameter('controller_node', value='')])
    client_node = rclpy.create_node('identifier_client', context=ros_context)
    client = client_node.create_client(IdentifyMinimalModel, '/identifier/identify')
    models: list[MinimalModel] = []
    client_node.create_subscription(MinimalModel, '/identifier/model', models.append, LATCHED)
    ros_executor.add_node(node)
    ros_executor.add_node(client_node)

    def call(**fields):
        assert spin_until(client.service_is_ready)
        future = client.call_async(IdentifyMinimalModel.Request(**fields))
        assert spin_until(future.done, timeout_s=60.0)
        return future.result()

    yield call, models
    node.on_shutdown()
    for each in (node, client_node):
        ros_executor.remove_node(each)
        each.destroy_node()


def test_identifies_from_a_bag_and_publishes_on_apply(identifier, bag, spin_until):
    call, models = identifier
    answer = call(bag_path=str(bag), joint='joint3', apply=True)
    assert answer.success, answer.message
    assert answer.model.gain == pytest.approx(0.0333, rel=0.05)
    assert answer.model.dead_zone_width == pytest.approx(0.5, rel=0.05)
    assert answer.model.joint == 'joint3' and answer.model.sample_count > 400
    assert answer.model.gain_stderr > 0.0
    assert answer.model.adequate and answer.model.verdict == 'adequate'
    assert 0.0 < answer.model.noise_floor < answer.model.residual_rms
    assert answer.model.whiteness_lags > 0 and answer.model.whiteness_p_value > 0.01
    assert answer.model.gain_dead_zone_width_correlation > 0.9
    assert 'adequate' in answer.message
    assert spin_until(lambda: models)
    assert models[-1].gain == answer.model.gain


def test_without_apply_nothing_is_published(identifier, bag, spin_until):
    call, models = identifier
    assert call(bag_path=str(bag), apply=False).success
    assert not spin_until(lambda: models, timeout_s=0.3)


@pytest.mark.parametrize('fields, words', [
    ({'bag_path': '/nonexistent/bag'}, 'no such bag'),
    ({'measurement_topic': '/other'}, 'it has'),
    ({'start_time': 100.0}, 'encoder samples in the window'),
    ({'valve_index': 3}, 'valve_index'),
    ({'model': 'bogus'}, 'model must be'),
    ({'sample_times': 'bogus'}, 'sample_times must be one of encoder, publish, receive'),
])
def test_failures_are_answers_with_the_reason(identifier, bag, fields, words):
    call, _models = identifier
    request = {'bag_path': str(bag), **fields}
    answer = call(**request)
    assert not answer.success
    assert words in answer.message


def test_an_inadequate_model_is_not_applied_unless_asked(identifier, inadequate_bag,
                                                         spin_until):
    call, models = identifier
    answer = call(bag_path=str(inadequate_bag), apply=True)
    assert not answer.success
    assert answer.model.success and not answer.model.adequate      # converged, inadequate
    assert answer.model.verdict == 'inadequate' and 'not white' in answer.model.verdict_reason
    assert answer.model.minimal_verdict == answer.model.extended_verdict == 'inadequate'
    assert 'NOT applied' in answer.message and 'apply_inadequate' in answer.message
    assert not spin_until(lambda: models, timeout_s=0.3)
    forced = call(bag_path=str(inadequate_bag), apply=True, apply_inadequate=True)
    assert forced.success, forced.message
    assert spin_until(lambda: models)
    assert models[-1].verdict == 'inadequate'


def test_an_adequate_extended_model_is_pushed_into_the_controller_atomically(
        ros_context, asymmetric_bag, spin_until):
    import threading

    from rclpy.executors import SingleThreadedExecutor

    from hydraulic_controllers.crane_controller_node import CraneControllerNode

    # The controller spins on an executor of its own (as in its own process): the identifier
    # waits for its answer inside the service callback.
    controller = CraneControllerNode(context=ros_context)
    controller_executor = SingleThreadedExecutor(context=ros_context)
    controller_executor.add_node(controller)
    spinner = threading.Thread(target=controller_executor.spin, daemon=True)
    spinner.start()
    node = IdentifierNode(context=ros_context, parameter_overrides=[
        Parameter('controller_node', value='/crane_controller')])
    client_node = rclpy.create_node('identifier_push_client', context=ros_context)
    client = client_node.create_client(IdentifyMinimalModel, '/identifier/identify')
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(node)
    executor.add_node(client_node)
    try:
        def wait(condition, timeout_s):
            import time
            end = time.monotonic() + timeout_s
            while not condition() and time.monotonic() < end:
                executor.spin_once(timeout_sec=0.05)
            return condition()

        assert wait(client.service_is_ready, 10.0)
        minimal_only = client.call_async(IdentifyMinimalModel.Request(
            bag_path=str(asymmetric_bag), apply=True, model='minimal'))
        assert wait(minimal_only.done, 60.0)
        assert not minimal_only.result().success          # inadequate: not pushed
        assert controller.get_parameter('direction_dependent').value is False
        future = client.call_async(IdentifyMinimalModel.Request(
            bag_path=str(asymmetric_bag), apply=True))
        assert wait(future.done, 60.0)
        answer = future.result()
        assert answer.success, answer.message
        model = answer.model
        assert model.model_kind == 'extended' and model.adequate
        assert model.minimal_verdict == 'inadequate' and model.extended_verdict == 'adequate'
        assert model.extended_criterion < model.minimal_criterion and model.criterion == 'BIC'
        assert model.residual_to_noise_ratio < 1.5
        assert model.gain_extending == pytest.approx(DIRECTION_DEPENDENT.gain_m_per_s, rel=0.02)
        assert model.gain_retracting == pytest.approx(
            DIRECTION_DEPENDENT.retracting_gain_m_per_s, rel=0.02)
        assert 'pushed into /crane_controller' in answer.message
        values = {name: controller.get_parameter(name).value for name in (
            'direction_dependent', 'gain_m_per_s', 'dead_time_s', 'gain_extending_m_per_s',
            'gain_retracting_m_per_s', 'dead_zone_width_extending', 'dead_zone_width_retracting')}
        assert values == {'direction_dependent': True, 'gain_m_per_s': model.gain,
                          'dead_time_s': model.dead_time,
                          'gain_extending_m_per_s': model.gain_extending,
                          'gain_retracting_m_per_s': model.gain_retracting,
                          'dead_zone_width_extending': model.dead_zone_width_extending,
                          'dead_zone_width_retracting': model.dead_zone_width_retracting}
        law = controller._controller.config
        assert law.direction_dependent and law.gain_extending == model.gain_extending
    finally:
        node.on_shutdown()
        controller_executor.shutdown(timeout_sec=1.0)
        spinner.join(timeout=5.0)
        for each in (node, client_node):
            executor.remove_node(each)
            each.destroy_node()
        executor.shutdown(timeout_sec=1.0)
        controller.destroy_node()
