"""``HYDRAULIC_CPU_AFFINITY``: a process pinned to the CPUs asked for, threads started later too."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from hydraulic_common.core.realtime import AFFINITY_VARIABLE, parse_cpu_list


@pytest.mark.parametrize('text, cpus', [('1', {1}), ('0-1', {0, 1}), ('0,2-3', {0, 2, 3}),
                                        (' 3 , 1 ', {1, 3})])
def test_cpu_lists_as_taskset_takes_them(text, cpus):
    assert parse_cpu_list(text) == cpus


@pytest.mark.parametrize('text', ['', 'a', '-1', '1-', '3-1', '1.5', '0,,1'])
def test_what_is_not_a_cpu_list_is_refused(text):
    with pytest.raises(ValueError):
        parse_cpu_list(text)


_CHILD = ('import os, threading\n'
          'from hydraulic_common.core.realtime import apply_realtime_priority\n'
          'print(apply_realtime_priority())\n'
          'seen = []\n'
          't = threading.Thread(target=lambda: seen.append(sorted(os.sched_getaffinity(0))))\n'
          't.start(); t.join()\n'
          'print(sorted(os.sched_getaffinity(0)), seen[0])\n')


def _child(value: str) -> tuple[str, str]:
    env = {name: text for name, text in os.environ.items()
           if name not in ('HYDRAULIC_REALTIME_PRIORITY', 'HYDRAULIC_GIL_SWITCH_INTERVAL_S')}
    env[AFFINITY_VARIABLE] = value
    result = subprocess.run([sys.executable, '-c', _CHILD], env=env, capture_output=True,
                            text=True, timeout=60)
    assert result.returncode == 0, result.stderr
    said, cpus = result.stdout.splitlines()
    return said, cpus


def test_a_pinned_process_and_its_later_threads_run_on_the_cpus_asked_for():
    cpu = min(os.sched_getaffinity(0))
    said, cpus = _child(str(cpu))
    assert said == f'CPU {cpu}'
    assert cpus == f'[{cpu}] [{cpu}]'


def test_a_bad_or_absent_cpu_leaves_the_process_unpinned_and_says_why():
    everywhere = sorted(os.sched_getaffinity(0))
    said, cpus = _child('4096')
    assert said.startswith(f"{AFFINITY_VARIABLE}='4096' refused (") and 'not pinned' in said
    assert cpus == f'{everywhere} {everywhere}'
    said, _cpus = _child('1-0')
    assert said == f"{AFFINITY_VARIABLE}: '1-0': the range 1-0 is reversed: not pinned"
