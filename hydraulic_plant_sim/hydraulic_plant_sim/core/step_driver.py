"""The contract between plant_sim and what decides when it steps: :class:`StepDriver` (ROS-free).

plant_sim's node keeps the topics, the parameters, the plant and its command gate; it steps
the model (``_advance``) and publishes the samples. *When* it steps, and on which clock, is
its step driver's: one per ``mode``, each in a module of its own beside the node
(:mod:`hydraulic_plant_sim.drivers`):

* ``realtime`` (:class:`~hydraulic_plant_sim.drivers.realtime_driver.RealtimeDriver`): on the
  wall clock (:mod:`~hydraulic_plant_sim.core.realtime_schedule`), stamped on the ROS clock,
  a command acting from when it arrived; composed, samples and commands go by a call
  (:mod:`hydraulic_common.core.local_delivery`);
* ``lockstep`` (:class:`~hydraulic_plant_sim.drivers.lockstep_driver.LockstepDriver`): once
  the command answering the latest sample has come (:mod:`~hydraulic_plant_sim.core.lockstep`),
  stamped on simulated time, which it publishes on ``/clock``.

The node calls :meth:`StepDriver.on_command`, :meth:`~StepDriver.command_clock_s`,
:meth:`~StepDriver.schedule_command`, :meth:`~StepDriver.stamp_sample` and
:meth:`~StepDriver.note_step` once per step or command: they are the hot path, one call each,
bound once at start-up. Messages, nodes and executors are opaque here.
"""

from __future__ import annotations

from typing import Any, Callable, NamedTuple, Protocol

__all__ = ['DriverCounters', 'StepDriver']


class DriverCounters(NamedTuple):
    """What a step driver has counted so far (a mode's counters are 0 in the other mode)."""

    overruns: int            # realtime: steps taken more than one period after their deadline
    max_lateness_s: float    # [s] realtime: the latest a step was taken after its deadline
    samples_skipped: int     # realtime: samples simulated without being published
    lockstep_timeouts: int   # lockstep: steps taken without the answer, after the timeout
    commands_by_call: int | None   # composed realtime: commands taken by a call (None: none
    #                                could be, the process does not deliver directly)


class StepDriver(Protocol):
    """How plant_sim takes its steps, in one ``mode``.

    Attributes
    ----------
    noncritical_mode : str
        How the node's publishers off the critical path write: ``'thread'`` (a writer thread
        that drops rather than blocks) or ``'inline'`` (recordings that do not depend on load).
    local_delivery : bool
        Whether a sample goes to readers composed in the same process by a call.
    """

    noncritical_mode: str
    local_delivery: bool

    # --- life cycle -----------------------------------------------------------------------
    def start(self, commands: Any) -> None:
        """End of the node's start-up: arrange for the loop to run; ``commands`` is the
        ``valve_command`` subscription (composed, a driver may take its messages by a call)."""

    def spin(self, executor: Any, running: Callable[[], bool]) -> bool:
        """The node is spun by its own ``spin``: run the loop here, in the executor's thread,
        until ``running()`` is false, and return True; False leaves the spinning to the node."""

    def run(self, wait: Callable[[float], object]) -> None:
        """The step loop, in the loop's thread, once the node is started (not paused): from
        the first sample (the node's ``_start_run``) until the end of the run or a stop.
        ``wait(timeout_s)`` passes up to that long, taking commands if it runs the executor."""

    def stop(self) -> None:
        """The node is shutting down: end any wait of the loop at once."""

    # --- per step and per command (the hot path) --------------------------------------------
    def on_command(self, message: Any) -> None:
        """The ``valve_command`` subscription's callback."""

    def command_clock_s(self, now_s: float) -> float:
        """[s] The clock a command's stamp is judged on, ``now_s`` being the simulated time
        of the latest sample. Called with the node's lock held."""

    def schedule_command(self, currents: tuple, sequence: int, config: Any,
                         now_s: float) -> None:
        """Put an admitted command answering sample ``sequence`` into the node's command
        schedule, from when it acts. Called with the node's lock held."""

    def stamp_sample(self, out: Any) -> None:
        """Stamp the sample about to be published (``builtin_interfaces/Time``)."""

    def note_step(self) -> None:
        """The plant stepped to a new sample (node's lock held)."""

    # --- status ------------------------------------------------------------------------------
    def stamp(self, out: Any) -> None:
        """Stamp a status message now, on the driver's clock."""

    def counters(self) -> DriverCounters:
        """The counters so far."""
