"""Start, watch and stop nodes as separate processes, the way ``ros2 run`` would - no launch.

The public surface of running scenarios without launch files, gathered from its modules:

* :mod:`~hydraulic_scenarios.processes` - :class:`ProcessGroup`, :class:`NodeProcess`,
  :func:`executable_command` (what ``ros2 run PKG EXE`` executes), :func:`child_environment`
  (DDS kept on loopback UDP), :func:`ros_args`;
* :mod:`~hydraulic_scenarios.graph_probe` - :class:`GraphProbe`, the scenario's own node that
  waits until the graph is connected, never a fixed sleep;
* :mod:`~hydraulic_scenarios.node_spec` - :class:`NodeSpec`, the layouts (one process per
  node or ``compose``);
* :mod:`~hydraulic_scenarios.scenario_runner` - :class:`ScenarioSpec` and
  :func:`run_scenario`, the one orchestration every scenario shares;
* :mod:`~hydraulic_scenarios.progress_bar` - :class:`ProgressBar`.
"""

from hydraulic_scenarios.graph_probe import GraphProbe
from hydraulic_scenarios.node_spec import (BAG_RECORDER, LAYOUT_VARIABLE, LAYOUTS, ComposedStart,
                                           NodeSpec, add_layout_option, apply_layout_option,
                                           compose_arguments, scenario_layout)
from hydraulic_scenarios.processes import (LaunchError, NodeProcess, ProcessGroup, WaitTimeout,
                                           child_environment, executable_command,
                                           process_group_members, ros_args)
from hydraulic_scenarios.progress_bar import ProgressBar
from hydraulic_scenarios.scenario_runner import (RunHooks, ScenarioRun, ScenarioSpec,
                                                 check_exit_codes, run_lockstep_scenario,
                                                 run_scenario)

__all__ = ['LaunchError', 'WaitTimeout', 'NodeProcess', 'ProcessGroup', 'GraphProbe',
           'ProgressBar', 'NodeSpec', 'ScenarioSpec', 'RunHooks', 'ScenarioRun', 'BAG_RECORDER',
           'run_scenario', 'run_lockstep_scenario', 'check_exit_codes', 'executable_command',
           'child_environment', 'ros_args', 'process_group_members',
           'LAYOUT_VARIABLE', 'LAYOUTS', 'scenario_layout', 'compose_arguments',
           'add_layout_option', 'apply_layout_option', 'ComposedStart']
