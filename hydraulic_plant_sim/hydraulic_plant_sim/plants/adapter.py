"""What plant_sim needs of one plant model: :class:`PlantAdapter` and :class:`ExtraOutput`."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable, Mapping

from hydraulic_common.parameters import ParameterSpec
from hydraulic_plant_sim.core.plant_model import PlantModel

__all__ = ['ExtraOutput', 'PlantAdapter']


@dataclass(frozen=True)
class ExtraOutput:
    """A further per-sample topic of a plant (e.g. ground truth used only for evaluation)."""

    topic: str
    message_type: type
    fill: Callable[[Any, Any], None]                   # (message, measurement) -> None
    # Called once on the message plant_sim keeps and refills every sample (names, frame_id,
    # sequence lengths), so that ``fill`` only overwrites values in place.
    init: Callable[[Any], None] | None = None
    # plant_sim's bool parameter that switches the topic off ('': always on).
    switch: str = ''
    # Fill and publish only while a subscription matches (a publish costs some 8 us, the
    # check under 1 us): for topics nobody in our own graph reads.
    when_subscribed: bool = False


@dataclass(frozen=True)
class PlantAdapter:
    """How plant_sim runs one core model.

    The model is a :class:`~hydraulic_plant_sim.core.plant_model.PlantModel`:
    ``step(current_a, dt_s)`` (``current_a``: a float for one valve, a tuple of floats for
    several; in A, already sanitised and clamped), ``measurement()``, ``reconfigure(config)``
    (keep the state, take new parameters); it may be given any parameters it declares in
    ``parameters``; seeds of random sources belong there too.
    Its measurement carries ``limits_active`` (a :mod:`hydraulic_plant_sim.core.limits`
    bitmask, or one per actuator) and the model a ``limit_counter``
    (:class:`~hydraulic_plant_sim.core.limits.LimitCounter`): plant_sim logs active limits
    from them, and ``fill_state`` copies the mask into the message.
    """

    name: str
    description: str
    parameters: tuple[ParameterSpec, ...]
    build_config: Callable[[Mapping[str, Any]], Any]   # parameter values -> model config
    make_model: Callable[[Any], PlantModel]            # config -> model
    valve_count: int
    rated_current_a: Callable[[Any], float]            # config -> rated current [A]
    state_topic: str
    state_type: type
    fill_state: Callable[[Any, Any], None]             # (message, measurement) -> None
    extra_outputs: tuple[ExtraOutput, ...] = ()
