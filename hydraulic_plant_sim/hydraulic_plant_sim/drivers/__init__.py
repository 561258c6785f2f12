"""plant_sim's step drivers: one module per ``mode``, registered here.

A driver decides when the node steps and on which clock
(:class:`~hydraulic_plant_sim.core.step_driver.StepDriver`): ``realtime``
(:mod:`~hydraulic_plant_sim.drivers.realtime_driver`) on the wall clock, ``lockstep``
(:mod:`~hydraulic_plant_sim.drivers.lockstep_driver`) with the controller. It is made with the
node, after its publishers and command schedule, and uses these of it (the host's side of the
contract):

* state: ``_sim`` (the :class:`~hydraulic_plant_sim.plant_sim_node.SimConfig`), ``_step`` (the
  latest published sample), ``_published_wall_s``, ``_stop`` (a :class:`threading.Event`),
  ``_schedule`` (the :class:`~hydraulic_plant_sim.core.command_schedule.CommandSchedule`),
  ``_state_pub``, ``_thread`` (the loop's thread, or None);
* steps: ``_start_run()`` (publish sample 0; the wall-clock start [s]), ``_advance(config,
  publish=True)``, ``_duration_reached(config)``, ``_publish_sample()``;
* commands: ``_take_command(message)`` (the gate and the schedule, timed for the timing log);
* the loop: ``_start_loop_thread()``, ``_run(wait)`` (the loop, failures reported),
  ``_fail(error)``.
"""

from __future__ import annotations

from hydraulic_plant_sim.drivers.lockstep_driver import LockstepDriver
from hydraulic_plant_sim.drivers.realtime_driver import RealtimeDriver

__all__ = ['DRIVERS', 'LockstepDriver', 'RealtimeDriver']

# The order is that of the mode parameter's choices (and its documentation).
DRIVERS = {'realtime': RealtimeDriver, 'lockstep': LockstepDriver}
