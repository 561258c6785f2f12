"""The installed CLIs on broken bags, run as a user would: exit 2, one line, no traceback."""

from __future__ import annotations

import subprocess

import pytest
from bag_corpus import broken_bags, write_run_bag

from hydraulic_scenarios.launch_free import child_environment, executable_command

PACKAGES = {'crane_identify_bag': 'hydraulic_identification', 'salvage_bag': 'hydraulic_recording'}


@pytest.fixture(scope='module')
def corpus(tmp_path_factory):
    root = tmp_path_factory.mktemp('cli_corpus')
    return broken_bags(write_run_bag(root / 'good', 'crane'), root / 'broken')


@pytest.mark.parametrize('executable, damage', [
    *[('crane_identify_bag', damage) for damage in ('truncated_half', 'no_metadata', 'empty_dir',
                                              'metadata_garbage', 'missing_path', 'empty_file')],
    # (what salvage_bag recovers: tests/core/test_bag_salvage.py)
    *[('salvage_bag', damage) for damage in ('truncated_to_magic', 'empty_dir', 'missing_path',
                                             'empty_file', 'storage_file_missing')],
])
def test_cli_exits_2_with_one_line_naming_the_bag(corpus, tmp_path, executable, damage):
    path = corpus[damage]
    result = subprocess.run(executable_command(PACKAGES[executable], executable)
                            + [str(path), '--out', str(tmp_path / 'out')],
                            env=child_environment(), capture_output=True, text=True,
                            timeout=120)
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert result.returncode == 2, result.stderr
    assert len(lines) == 1 and 'Traceback' not in result.stderr, result.stderr
    assert lines[0].startswith(f'{executable}: ') and str(path) in lines[0]
    assert not (tmp_path / 'out').exists()
