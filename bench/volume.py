"""``python -m bench.volume``: the volume tests at full volume, a check that fails loudly.

The fuzz and race tests (``tests/volume.py``) run in ``make test`` at a fraction of their
volume; here the same tests run under pytest with ``HYDRAULIC_TEST_VOLUME=bench``: 10^6
random plant commands and the hypothesis example counts of tests/core/test_command_path_fuzz.py,
the callbacks' counts of tests/node/test_command_path_fuzz_node.py, 1000 atomic retunings in
tests/node/test_parameter_matrix_node.py. Exit code 1 (and
``passed: false`` in ``make bench``'s result) when any of them fails.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

__all__ = ['TESTS', 'run', 'main']

REPO = Path(__file__).resolve().parents[1]
TESTS = [
    'tests/core/test_command_path_fuzz.py::test_random_commands_never_apply_an_unsafe_current',
    'tests/core/test_command_path_fuzz.py::test_gate_admits_only_safe_currents_or_rejects',
    'tests/core/test_command_path_fuzz.py::'
    'test_force_law_sequences_keep_a_finite_state_and_a_safe_output',
    'tests/core/test_command_path_fuzz.py::'
    'test_safe_command_output_is_always_finite_and_within_the_limit',
    'tests/node/test_command_path_fuzz_node.py::'
    'test_plant_on_command_never_schedules_an_unsafe_current',
    'tests/node/test_command_path_fuzz_node.py::'
    'test_controller_callbacks_never_send_an_unsafe_current',
    'tests/node/test_parameter_matrix_node.py::'
    'test_atomic_retunings_while_running_never_mix_old_and_new',
]


def run(timeout_s: float = 1800.0) -> dict:
    """The tests of :data:`TESTS` at the bench's volume; their outcome and printed counts."""
    env = dict(os.environ, HYDRAULIC_TEST_VOLUME='bench')
    started_s = time.monotonic()
    process = subprocess.run([sys.executable, '-m', 'pytest', '-q', '-p', 'no:cacheprovider',
                              '-o', 'addopts=', *TESTS], cwd=REPO, env=env,
                             capture_output=True, text=True, timeout=timeout_s)
    return {'passed': process.returncode == 0, 'exit_code': process.returncode,
            'tests': len(TESTS), 'seconds': time.monotonic() - started_s,
            'output_tail': (process.stdout + process.stderr)[-4000:]}


def main() -> int:
    result = run()
    print(result['output_tail'])
    verdict = 'PASS' if result['passed'] else 'FAIL'
    print(f'bench.volume: {verdict}, {result["tests"]} tests at full volume in '
          f'{result["seconds"]:.0f} s (pytest exit {result["exit_code"]})')
    return 0 if result['passed'] else 1


if __name__ == '__main__':
    raise SystemExit(main())
