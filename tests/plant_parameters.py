"""plant_sim parameters the process tests share."""

from __future__ import annotations

from typing import Any, Mapping

__all__ = ['EVERY_SAMPLE', 'plant_sim_setup']

# For realtime runs whose every sample is checked (recordings without a gap): catch up however
# far behind a loaded test machine leaves the plant. plant_sim's default (realtime_max_lag_s
# 0.25 s) drops the samples due longer ago than that, so that its watchdog never runs late.
EVERY_SAMPLE = {'mode': 'realtime', 'realtime_max_lag_s': 10.0}


def plant_sim_setup(values: Mapping[str, Any]) -> tuple:
    """What plant_sim makes of its parameters ``values`` (``model`` among them) on top of its
    tables' defaults: ``(plant, model config, sim values)`` - the plant of ``PLANTS``, its
    model's config, and the simulator's own parameters (for the in-process reference runs)."""
    from hydraulic_plant_sim.plant_sim_node import SIM_PARAMETERS
    from hydraulic_plant_sim.plants import PLANTS

    values = dict(values)
    plant = PLANTS[values.pop('model')]
    names = {spec.name for spec in plant.parameters}
    model_values = {spec.name: spec.default for spec in plant.parameters}
    model_values.update({k: v for k, v in values.items() if k in names})
    sim = SIM_PARAMETERS.defaults()
    sim.update({k: v for k, v in values.items() if k not in names})
    return plant, plant.build_config(model_values), sim
