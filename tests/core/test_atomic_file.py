"""Outputs written through hydraulic_common.core.atomic_file are whole or absent, never partial."""

from __future__ import annotations

import json
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from hydraulic_common.core.atomic_file import atomic_output, write_atomically

REPO = Path(__file__).resolve().parents[2]
OLD = json.dumps({'run': 'old'}) + '\n'


def test_write_atomically_replaces_the_file_and_leaves_no_temporary(tmp_path):
    path = tmp_path / 'out' / 'metrics.json'
    write_atomically(path, OLD)
    write_atomically(path, b'{"run": "new"}\n')
    assert json.loads(path.read_text()) == {'run': 'new'}
    assert [p.name for p in path.parent.iterdir()] == ['metrics.json']


def test_an_exception_during_the_write_keeps_the_old_file(tmp_path):
    path = tmp_path / 'metrics.json'
    path.write_text(OLD)
    with pytest.raises(RuntimeError, match='injected'):
        with atomic_output(path) as tmp:
            tmp.write_text('{"run": "new", "half')
            raise RuntimeError('injected')
    assert path.read_text() == OLD
    assert [p.name for p in tmp_path.iterdir()] == ['metrics.json']


def test_an_exception_during_a_first_write_leaves_no_file(tmp_path):
    with pytest.raises(RuntimeError):
        with atomic_output(tmp_path / 'table1.json') as tmp:
            tmp.write_text('{')
            raise RuntimeError('injected')
    assert list(tmp_path.iterdir()) == []


_KILLED_WRITER = r'''
import json, sys
from pathlib import Path
from hydraulic_common.core.atomic_file import atomic_output
path, started = Path(sys.argv[1]), Path(sys.argv[2])
with atomic_output(path) as tmp:
    with open(tmp, 'w') as out:
        out.write('{"samples": [')
        for index in range(10 ** 9):           # a large metrics file: killed long before its end
            out.write(f'{index}, ')
            if index == 100000:
                out.flush()
                started.touch()
'''


def test_a_writer_killed_mid_write_leaves_the_old_file_whole(tmp_path):
    path = tmp_path / 'metrics.json'
    path.write_text(OLD)
    started = tmp_path / 'started'
    writer = subprocess.Popen([sys.executable, '-c', _KILLED_WRITER, str(path), str(started)])
    try:
        deadline = time.monotonic() + 60.0
        while not started.exists():
            assert writer.poll() is None, 'the writer ended before it was killed'
            assert time.monotonic() < deadline, 'the writer did not start writing'
            time.sleep(0.01)
        writer.send_signal(signal.SIGKILL)
        writer.wait(10.0)
    finally:
        if writer.poll() is None:
            writer.kill()
    assert path.read_text() == OLD
    # What the killed writer left is a hidden temporary, never the file itself:
    leftovers = [p for p in tmp_path.iterdir() if p.name not in ('metrics.json', 'started')]
    assert all(p.name.startswith('.metrics.') for p in leftovers)


@pytest.mark.parametrize('source', [
    'hydraulic_scenarios/hydraulic_scenarios/force_scenario.py',
    'hydraulic_scenarios/hydraulic_scenarios/pwm_scenario.py',
    'hydraulic_scenarios/hydraulic_scenarios/stewart_scenario.py',
    'hydraulic_scenarios/hydraulic_scenarios/crane_runs.py',
    'hydraulic_scenarios/hydraulic_scenarios/crane_scenario.py',
    'hydraulic_scenarios/hydraulic_scenarios/crane_autotune.py',
    'hydraulic_scenarios/hydraulic_scenarios/crane_study.py',
    'bench/__main__.py', 'bench/soak.py'])
def test_scenarios_and_bench_write_their_reports_atomically(source):
    text = (REPO / source).read_text()
    assert not re.search(r'\.write_(text|bytes)\(|open\([^)]*[\'"]w', text), \
        f'{source} writes a file directly; use hydraulic_common.core.atomic_file'
    assert 'write_atomically(' in text
