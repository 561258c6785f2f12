"""``identifier``: identify a crane joint's minimal model from a bag, on request.

(Also a force actuator's linear model: ``~/identify_force``, see
:mod:`hydraulic_identification.force_identification_service`.)

Service ``~/identify`` (hydraulic_interfaces/IdentifyMinimalModel): reads the bag at
``bag_path`` (topics from the request, ``""`` = this node's defaults), fits K, Td, W
(:mod:`hydraulic_identification.core.minimal_model`) over the requested window and answers
with the model. Every failure (missing, never closed, truncated or corrupt bag, missing, empty
or mistyped topic, too little excitation) is an answer with ``success = false`` and the reason
naming the bag - the node keeps running.

Every answer carries the fit's quality (noise floor, residual ratio, whiteness, parameter
correlations) and its verdict, ``adequate`` or ``inadequate`` with the reason
(:func:`~hydraulic_identification.core.fit_quality.assess_fit`). An inadequate model is
neither published nor pushed, even with ``apply``, unless the request sets
``apply_inadequate``: a converged fit of a model that does not explain the data would tune
the controller on wrong numbers; the answer then has ``success = false`` and says why.

With ``apply`` and a successful fit the model is also published on ``~/model``
(hydraulic_interfaces/MinimalModel, latched) and, if ``controller_node`` is set, pushed into
that node through its standard parameter service as ``gain_m_per_s``, ``dead_time_s`` and
``dead_zone_width`` (what ``crane_controller`` declares; it re-derives its tuning from them).
``set_parameters_atomically`` is used rather than ``set_parameters``: the three take effect
together between two control cycles, or not at all. The answer says whether the controller
accepted them.

**Model choice** (request ``model``): ``""``/``auto`` fits the minimal and the extended model
(direction-dependent K+/K-, W+/W-: :mod:`hydraulic_identification.core.extended_model`) and
keeps the minimal one if adequate, else the one of lower BIC; ``minimal`` fits only the minimal
one. The answer's ``model`` says which (``model_kind``), with both verdicts and both BICs; its
quality fields are the chosen model's, and that verdict gates ``apply``. An extended model is
pushed as ``direction_dependent = true`` with ``gain_extending_m_per_s``,
``gain_retracting_m_per_s``, ``dead_zone_width_extending``, ``dead_zone_width_retracting``
(and K, W as the means of the two directions, Td), a minimal one with
``direction_dependent = false`` - all in the same atomic call. ``sample_times`` (``publish``,
``receive``) times the samples as a host sees them instead of by the encoder's stamps.

The fit runs inside the service call (100 s of 1 kHz data take well under a second), so the
node answers nothing else meanwhile.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Mapping

from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import SetParametersAtomically
import rclpy
from rclpy.executors import SingleThreadedExecutor

from hydraulic_common.node_runtime import StoppableNode, run_node
from hydraulic_common.parameters import ParameterSpec, ParameterTable, declare_table
from hydraulic_common.qos import LATCHED_QOS
from hydraulic_identification.core.extended_model import identify_crane_model
from hydraulic_identification.core.crane_bag import (DEFAULT_COMMAND_TOPIC,
                                                     DEFAULT_MEASUREMENT_TOPIC,
                                                     load_crane_experiment)
from hydraulic_identification.core.fit_quality import IdentificationError
from hydraulic_identification.service_support import attempt, double_parameter
from hydraulic_identification.force_identification_service import (
    FORCE_IDENTIFICATION_ROWS, attach_force_identification)
from hydraulic_interfaces.msg import MinimalModel
from hydraulic_interfaces.srv import IdentifyMinimalModel

__all__ = ['IDENTIFIER_PARAMETERS', 'IdentifierNode', 'main']

IDENTIFIER_PARAMETERS = ParameterTable([
    ParameterSpec('command_topic', DEFAULT_COMMAND_TOPIC,
                  'ValveCommand topic in the bag when the request leaves it empty.'),
    ParameterSpec('measurement_topic', DEFAULT_MEASUREMENT_TOPIC,
                  'CraneJointMeasurement topic in the bag when the request leaves it empty.'),
    ParameterSpec('method', 'trf',
                  'Least squares: trf (bounded trust region) or lm (Levenberg-Marquardt on '
                  'a reparameterisation).', choices=('trf', 'lm')),
    ParameterSpec('controller_node', '',
                  'Node to push K, Td, W into on apply (e.g. /crane_controller; "": none).'),
    ParameterSpec('push_timeout_s', 5.0,
                  'Wall time to wait for the controller\'s SetParameters answer.', 's',
                  0.1, 600.0),
] + FORCE_IDENTIFICATION_ROWS)


@dataclass(frozen=True)
class IdentifierConfig:
    command_topic: str
    measurement_topic: str
    method: str
    controller_node: str
    push_timeout_s: float


def _build(values: Mapping[str, Any]) -> IdentifierConfig:
    config = IdentifierConfig(**{n: values[n] for n in IdentifierConfig.__dataclass_fields__})
    if not config.command_topic or not config.measurement_topic:
        raise ValueError('command_topic and measurement_topic must not be empty')
    return config


def _fill_quality(model: MinimalModel, quality) -> None:
    model.noise_floor = quality.noise_floor_m
    model.residual_to_noise_ratio = quality.residual_to_noise_ratio
    model.whiteness_block = quality.block_s
    model.whiteness_lags = quality.whiteness_lags
    model.whiteness_statistic = quality.ljung_box_q
    model.whiteness_p_value = quality.ljung_box_p_value
    model.block_autocorrelation = [float(r) for r in quality.block_autocorrelation]
    correlation = quality.parameter_correlation
    model.gain_dead_time_correlation = float(correlation[0, 1])
    model.gain_dead_zone_width_correlation = float(correlation[0, 2])
    model.dead_time_dead_zone_width_correlation = float(correlation[1, 2])
    model.adequate = quality.adequate
    model.verdict = quality.verdict
    model.verdict_reason = quality.reason


_MODEL_CHOICES = {'': 'always', 'auto': 'always', 'minimal': 'never'}


def _fill_choice(model: MinimalModel, selection, sample_times: str) -> None:
    """The fields of the chosen model and of the choice (MinimalModel.msg documents them)."""
    chosen, minimal, extended = selection.model, selection.minimal, selection.extended
    model.gain = chosen.gain
    model.dead_time = chosen.dead_time_s
    model.dead_zone_width = chosen.dead_zone_width
    model.residual_rms = chosen.residual_rms_m
    model.sample_count = chosen.sample_count
    model.iterations = chosen.iterations
    model.success = chosen.success
    model.message = chosen.message
    _fill_quality(model, chosen.quality)
    model.model_kind = selection.chosen
    model.criterion = selection.criterion
    model.choice_reason = selection.reason
    model.minimal_criterion = selection.minimal_bic
    model.extended_criterion = selection.extended_bic
    model.minimal_adequate = minimal.adequate
    model.minimal_verdict = minimal.verdict
    model.minimal_verdict_reason = minimal.quality.reason
    model.minimal_residual_rms = minimal.residual_rms_m
    model.extended_verdict = selection.extended_verdict
    model.extended_verdict_reason = (extended.quality.reason if extended is not None
                                     else selection.extended_note)
    model.extended_residual_rms = extended.residual_rms_m if extended is not None else math.nan
    model.sample_times = sample_times
    if selection.chosen == 'extended':
        model.gain_stderr = math.hypot(chosen.gain_extending_stderr,
                                       chosen.gain_retracting_stderr) / 2.0
        model.dead_time_stderr = chosen.dead_time_stderr_s
        model.dead_zone_width_stderr = math.hypot(chosen.dead_zone_width_extending_stderr,
                                                  chosen.dead_zone_width_retracting_stderr) / 2.0
        model.gain_dead_time_correlation = math.nan     # 5 x 5 in the fit: not one K, W
        model.gain_dead_zone_width_correlation = math.nan
        model.dead_time_dead_zone_width_correlation = math.nan
        for name in ('gain_extending', 'gain_retracting', 'dead_zone_width_extending',
                     'dead_zone_width_retracting'):
            setattr(model, name, getattr(chosen, name))
            setattr(model, name + '_stderr', getattr(chosen, name + '_stderr'))
    else:
        model.gain_stderr = chosen.gain_stderr
        model.dead_time_stderr = chosen.dead_time_stderr_s
        model.dead_zone_width_stderr = chosen.dead_zone_width_stderr
        model.gain_extending = model.gain_retracting = chosen.gain
        model.dead_zone_width_extending = model.dead_zone_width_retracting = \
            chosen.dead_zone_width
        model.gain_extending_stderr = model.gain_retracting_stderr = chosen.gain_stderr
        model.dead_zone_width_extending_stderr = model.dead_zone_width_retracting_stderr = \
            chosen.dead_zone_width_stderr


def _push_parameters(model: MinimalModel) -> list[Parameter]:
    """What the controller gets: K, Td, W and the direction-dependent model, in one call."""
    extended = model.model_kind == 'extended'
    double = double_parameter
    parameters = [double('gain_m_per_s', model.gain), double('dead_time_s', model.dead_time),
                  double('dead_zone_width', model.dead_zone_width),
                  Parameter(name='direction_dependent', value=ParameterValue(
                      type=ParameterType.PARAMETER_BOOL, bool_value=extended))]
    if extended:
        parameters += [double('gain_extending_m_per_s', model.gain_extending),
                       double('gain_retracting_m_per_s', model.gain_retracting),
                       double('dead_zone_width_extending', model.dead_zone_width_extending),
                       double('dead_zone_width_retracting', model.dead_zone_width_retracting)]
    return parameters


class IdentifierNode(StoppableNode):
    #: Composed, it spins on an executor and a thread of its own: a service call runs a fit of
    #: tenths of a second, which on the loop's thread would hold the plant for as long.
    own_thread = True

    def __init__(self, **kwargs) -> None:
        super().__init__('identifier', **kwargs)
        self._config = declare_table(self, IDENTIFIER_PARAMETERS, _build, self._apply)
        self._model_pub = self.create_publisher(MinimalModel, '~/model', LATCHED_QOS)
        self.create_service(IdentifyMinimalModel, '~/identify', self._on_identify)
        # The push waits for the controller's answer inside the service callback: its client
        # lives on a helper node with an executor of its own, spun only here.
        self._push_node = rclpy.create_node(f'{self.get_name()}_push',
                                            namespace=self.get_namespace(),
                                            context=self.context)
        self._push_executor = SingleThreadedExecutor(context=self.context)
        self._push_executor.add_node(self._push_node)
        self._push_clients: dict[str, Any] = {}
        attach_force_identification(self)    # ~/identify_force, for force_controller

    def _apply(self, config: IdentifierConfig, _changed: frozenset[str]) -> None:
        self._config = config

    def _on_identify(self, request, response):
        config = self._config
        sample_times = request.sample_times or 'encoder'
        def compute():
            if request.model not in _MODEL_CHOICES:
                raise IdentificationError(f'model must be "", "auto" or "minimal", got '
                                          f'{request.model!r}')
            data = load_crane_experiment(request.bag_path,
                                         request.command_topic or config.command_topic,
                                         request.measurement_topic or config.measurement_topic,
                                         int(request.valve_index), float(request.start_time),
                                         float(request.end_time), sample_times)
            return data, identify_crane_model(data, method=config.method,
                                              extended=_MODEL_CHOICES[request.model])

        result = attempt(self.get_logger(), response, 'identification', request.bag_path,
                         compute)
        if result is None:
            return response
        data, selection = result
        fit = selection.model
        model = response.model
        model.header.stamp = self.get_clock().now().to_msg()
        model.joint = request.joint
        model.source = data.source
        _fill_choice(model, selection, sample_times)
        response.success = fit.success
        parameters = (f'K+ = {fit.gain_extending:.4g}, K- = {fit.gain_retracting:.4g} m/s, '
                      f'Td = {fit.dead_time_s:.4g} s, W+ = {fit.dead_zone_width_extending:.4g}, '
                      f'W- = {fit.dead_zone_width_retracting:.4g}'
                      if selection.chosen == 'extended' else
                      f'K = {fit.gain:.4g} m/s, Td = {fit.dead_time_s:.4g} s, '
                      f'W = {fit.dead_zone_width:.4g}')
        summary = (f'{selection.chosen} model: {parameters} from {fit.sample_count} samples '
                   f'({fit.iterations} iterations, {fit.compute_time_s:.2f} s); '
                   f'{fit.quality.verdict}: {fit.quality.reason}; choice: {selection.reason}; '
                   f'minimal {selection.minimal.verdict}, extended '
                   f'{selection.extended_verdict}')
        if not fit.success:
            response.message = f'not converged: {fit.message} ({summary})'
        elif request.apply and not fit.quality.adequate and not request.apply_inadequate:
            response.success = False
            response.message = (f'{summary}; NOT applied (neither published nor pushed): the '
                                f'model is inadequate; set apply_inadequate to apply it anyway')
            self.get_logger().warn(response.message)
            return response
        elif request.apply:
            self._model_pub.publish(model)
            summary += '; published on ' + self._model_pub.topic_name
            if config.controller_node:
                pushed, reason = self._push(config, model)
                summary += (f'; pushed into {config.controller_node}' if pushed else
                            f'; NOT pushed into {config.controller_node}: {reason}')
                response.success = pushed
            response.message = summary
        else:
            response.message = summary
        self.get_logger().info(response.message)
        return response

    def _push(self, config: IdentifierConfig, model: MinimalModel) -> tuple[bool, str]:
        return self.push_parameters(config.controller_node, _push_parameters(model))

    def push_parameters(self, node_name: str, parameters: list[Parameter]) -> tuple[bool, str]:
        """Set ``parameters`` of ``node_name`` in one ``set_parameters_atomically`` call;
        returns (accepted, reason)."""
        timeout_s = self._config.push_timeout_s
        service = node_name.rstrip('/') + '/set_parameters_atomically'
        client = self._push_clients.get(service)
        if client is None:
            client = self._push_node.create_client(SetParametersAtomically, service)
            self._push_clients[service] = client
        if not client.wait_for_service(timeout_sec=timeout_s):
            return False, f'service {service} not available'
        future = client.call_async(SetParametersAtomically.Request(parameters=parameters))
        self._push_executor.spin_until_future_complete(future, timeout_s)
        if not future.done() or future.result() is None:
            return False, f'no answer from {service} within {timeout_s:g} s'
        result = future.result().result
        return result.successful, result.reason

    def on_shutdown(self) -> None:
        self._push_executor.remove_node(self._push_node)
        self._push_node.destroy_node()


def main(args: list[str] | None = None) -> int:
    return run_node(IdentifierNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
