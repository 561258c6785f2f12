"""The contract between plant_sim and a plant model: :class:`PlantModel` (ROS-free).

plant_sim runs every model the same way - the realtime schedule and lockstep call
``step(current_a, dt_s)`` once per segment of constant command, read ``measurement()`` once
per sample, and a parameter change calls ``reconfigure(config)`` between steps - so a new
model needs nothing of the node but this (CONTRIBUTING.md, "Adding a plant model"). The four
models of :mod:`hydraulic_plant_sim.core` satisfy it; ``tests/node/test_plant_model_contract.py``
checks each through its adapter.

One step contract for all: ``dt_s`` a finite number > 0 (:func:`require_step_length`; the
command schedule never cuts an empty segment, so no caller needs 0), else ``ValueError``
naming ``dt_s`` with the state untouched; ``time_s`` a read-only property, the model time
the steps have advanced.
"""

from __future__ import annotations

from typing import Any, NamedTuple, Protocol, runtime_checkable

from hydraulic_models.validation import require_real

from hydraulic_plant_sim.core.limits import LimitCounter

__all__ = ['PlantModel', 'PlantMeasurement', 'require_step_length']


def require_step_length(dt_s: object) -> float:
    """``dt_s`` as a float if it is a finite number > 0 (every model's ``step``).

    Raises
    ------
    ValueError
        Naming ``dt_s`` otherwise.
    """
    length_s = require_real('dt_s', dt_s)
    if length_s <= 0.0:
        raise ValueError(f'dt_s must be > 0, got {length_s!r}')
    return length_s


class PlantMeasurement(Protocol):
    """What plant_sim reads of every measurement (a NamedTuple of the model's own fields)."""

    #: :mod:`hydraulic_plant_sim.core.limits` bitmask (one per actuator for several)
    limits_active: Any


@runtime_checkable
class PlantModel(Protocol):
    """A ROS-free plant model as plant_sim runs it.

    Attributes
    ----------
    limit_counter : LimitCounter
        Counts how long each physical limit (end stop, cavitation, saturation) was active;
        plant_sim logs from it.
    """

    limit_counter: LimitCounter

    @property
    def time_s(self) -> float:
        """Model time [s]: 0 at the start, advanced by each :meth:`step`."""

    def step(self, current_a: Any, dt_s: float) -> None:
        """Integrate ``dt_s`` [s] under the valve input ``current_a`` (a float for one valve,
        a tuple for several; already sanitised and clamped by plant_sim).

        ``dt_s`` must be a finite number > 0 (:func:`require_step_length`), else
        ``ValueError`` and the state is left as it was."""

    def measurement(self) -> NamedTuple:
        """The sensors' values now (a NamedTuple with ``limits_active``)."""

    def reconfigure(self, config: Any) -> None:
        """Take new parameters, keep the state (pressures, positions, time)."""
