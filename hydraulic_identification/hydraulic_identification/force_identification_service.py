"""The ``identifier``'s force-actuator service: ``~/identify_force`` (IdentifyForceModel).

Reads the bag at ``bag_path`` (``ActuatorState`` and ``ValveCommand`` topics from the request,
``""`` = the ``force_*`` parameters), fits Conrad & Jensen's linear model
(:mod:`hydraulic_identification.core.force_model`) over the window and answers with the model,
its standard errors and its verdict. Every failure (bad bag, missing or empty topic, no
excitation) is an answer with ``success = false`` naming the bag; the node keeps running.

With ``apply`` and an adequate fit the model is published latched on ``~/force_model``
(hydraulic_interfaces/ForceActuatorModel) and, if ``force_controller_node`` is set, pushed into
that node as its ``model_*`` parameters in one ``set_parameters_atomically`` call: the
controller redesigns all five strategies from it between two control cycles, or refuses the
whole set (and keeps its design). An inadequate model is neither published nor pushed unless
``apply_inadequate``. Its own module, so the crane's service in ``identifier_node`` stays as it
is; the node attaches it with :func:`attach_force_identification`.
"""

from __future__ import annotations

import math

from hydraulic_common.parameters import ParameterSpec
from hydraulic_common.qos import LATCHED_QOS
from hydraulic_identification.core.force_model import (DEFAULT_COMMAND_TOPIC,
                                                       DEFAULT_STATE_TOPIC, ForceModelFit,
                                                       controller_parameters,
                                                       identify_force_model,
                                                       load_force_experiment)
from hydraulic_identification.service_support import attempt, double_parameter
from hydraulic_interfaces.msg import ForceActuatorModel
from hydraulic_interfaces.srv import IdentifyForceModel
from hydraulic_models.conrad_jensen import ConradJensenParameters

__all__ = ['FORCE_IDENTIFICATION_ROWS', 'attach_force_identification', 'fill_force_model']

_PAPER = ConradJensenParameters()

#: The identifier's parameters for this service (rows of its table).
FORCE_IDENTIFICATION_ROWS = [
    ParameterSpec('force_state_topic', DEFAULT_STATE_TOPIC,
                  'ActuatorState topic in the bag when an IdentifyForceModel request leaves it '
                  'empty.'),
    ParameterSpec('force_command_topic', DEFAULT_COMMAND_TOPIC,
                  'ValveCommand topic in the bag when an IdentifyForceModel request leaves it '
                  'empty.'),
    ParameterSpec('force_start_time_s', 0.2,
                  'Window start of a request with start_time 0 (past the force excitation\'s '
                  'settling).', 's', 0.0, 1e6),
    ParameterSpec('force_piston_area_m2', _PAPER.piston_area_m2,
                  'Piston area given to the force identification (request value 0).', 'm^2',
                  1e-6, 1e-1),
    ParameterSpec('force_supply_pressure_pa', _PAPER.supply_pressure_pa,
                  'Supply pressure given to the force identification (request value 0).', 'Pa',
                  1e5, 1e8),
    ParameterSpec('force_controller_node', '',
                  'Node to push the identified force model into on apply (e.g. '
                  '/force_controller; "": none).'),
]


def fill_force_model(model: ForceActuatorModel, fit: ForceModelFit) -> None:
    e = fit.stderr
    model.valve_time_constant_1 = fit.valve_time_constant_1_s
    model.valve_time_constant_2 = fit.valve_time_constant_2_s
    model.valve_time_constant_sum = fit.valve_time_constant_sum_s
    model.pressure_time_constant = fit.pressure_time_constant_s
    model.flow_gain = fit.flow_gain_m3_per_s_a
    model.flow_gain_coefficient = fit.flow_gain_coefficient
    model.total_leakage = fit.total_leakage_m3_per_s_pa
    model.capacitance = fit.capacitance_m3_per_pa
    model.dead_time = fit.dead_time_s
    model.viscous_friction = math.nan
    model.valve_time_constant_1_stderr = e['valve_time_constant_1_s']
    model.valve_time_constant_2_stderr = e['valve_time_constant_2_s']
    model.valve_time_constant_sum_stderr = e['valve_time_constant_sum_s']
    model.pressure_time_constant_stderr = e['pressure_time_constant_s']
    model.flow_gain_stderr = e['flow_gain_m3_per_s_a']
    model.total_leakage_stderr = e['total_leakage_m3_per_s_pa']
    model.capacitance_stderr = e['capacitance_m3_per_pa']
    model.dead_time_stderr = e['dead_time_s']
    model.viscous_friction_stderr = math.nan
    model.working_force = fit.working_force_n
    model.piston_area = fit.piston_area_m2
    model.supply_pressure = fit.supply_pressure_pa
    model.residual_rms = fit.residual_rms_n
    model.sample_count = fit.sample_count
    model.success = fit.success
    model.message = fit.message
    model.source = fit.source
    quality = fit.quality
    model.noise_floor = quality.noise_floor_m
    model.residual_to_noise_ratio = quality.residual_to_noise_ratio
    model.whiteness_p_value = quality.ljung_box_p_value
    model.explained_variance = fit.explained_variance
    model.adequate = quality.adequate
    model.verdict = quality.verdict
    model.verdict_reason = quality.reason


def attach_force_identification(node) -> None:
    """Create ``~/identify_force`` and ``~/force_model`` on the identifier ``node``.

    ``node`` declares :data:`FORCE_IDENTIFICATION_ROWS` and offers
    ``push_parameters(target, parameters) -> (accepted, reason)``.
    """
    publisher = node.create_publisher(ForceActuatorModel, '~/force_model', LATCHED_QOS)

    def value(name: str):
        return node.get_parameter(name).value

    def on_identify(request, response):
        def compute():
            data = load_force_experiment(
                request.bag_path, request.state_topic or value('force_state_topic'),
                request.command_topic or value('force_command_topic'),
                float(request.start_time) or value('force_start_time_s'),
                float(request.end_time))
            return identify_force_model(data, float(request.piston_area)
                                        or value('force_piston_area_m2'),
                                        float(request.supply_pressure)
                                        or value('force_supply_pressure_pa'))

        fit = attempt(node.get_logger(), response, 'force identification', request.bag_path,
                      compute)
        if fit is None:
            return response
        model = response.model
        model.header.stamp = node.get_clock().now().to_msg()
        fill_force_model(model, fit)
        summary = (f'T1 {fit.valve_time_constant_1_s * 1e3:.3g} ms, T2 '
                   f'{fit.valve_time_constant_2_s * 1e3:.3g} ms, T3 '
                   f'{fit.pressure_time_constant_s * 1e3:.3g} ms, delay '
                   f'{fit.dead_time_s * 1e3:.3g} ms, kq {fit.flow_gain_m3_per_s_a:.4g}, ct '
                   f'{fit.total_leakage_m3_per_s_pa:.4g}, C {fit.capacitance_m3_per_pa:.4g} '
                   f'from {fit.sample_count} samples ({fit.compute_time_s:.2f} s); '
                   f'{fit.verdict}: {fit.quality.reason}')
        response.success = fit.success
        if not fit.success:
            response.message = f'not converged: {fit.message} ({summary})'
        elif request.apply and not fit.adequate and not request.apply_inadequate:
            response.success = False
            response.message = (f'{summary}; NOT applied (neither published nor pushed): the '
                                f'model is inadequate; set apply_inadequate to apply it anyway')
        elif request.apply:
            publisher.publish(model)
            summary += '; published on ' + publisher.topic_name
            target = value('force_controller_node')
            if target:
                parameters = [double_parameter(name, number)
                              for name, number in controller_parameters(fit).items()]
                pushed, reason = node.push_parameters(target, parameters)
                summary += (f'; pushed into {target}' if pushed else
                            f'; NOT pushed into {target}: {reason}')
                response.success = pushed
            response.message = summary
        else:
            response.message = summary
        (node.get_logger().info if response.success else node.get_logger().warn)(
            response.message)
        return response

    node.create_service(IdentifyForceModel, '~/identify_force', on_identify)
