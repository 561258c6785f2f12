"""The shipped params files (``<package>/config/<node>.yaml``) apply to a node under any name.

They are keyed ``/**``: a file keyed by the node's own name (``force_controller:``) stops
applying, without a word, as soon as the node is renamed (``-r __node:=...``) or moved
(``-r __ns:=...``), which the README advises for running two of them.
"""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

REPO = Path(__file__).resolve().parents[2]
SHIPPED = sorted(REPO.glob('*/config/*.yaml'))


def test_every_shipped_params_file_is_keyed_for_any_node_name():
    assert len(SHIPPED) >= 10
    for path in SHIPPED:
        content = yaml.safe_load(path.read_text())
        assert list(content) == ['/**'], path
        assert list(content['/**']) == ['ros__parameters'], path
        assert content['/**']['ros__parameters'], path


def _edited_copy(tmp_path: Path, package: str, node: str, name: str, value) -> Path:
    content = yaml.safe_load((REPO / package / 'config' / f'{node}.yaml').read_text())
    parameters = content['/**']['ros__parameters']
    assert name in parameters and parameters[name] != value
    parameters[name] = value
    path = tmp_path / f'{node}.yaml'
    path.write_text(yaml.safe_dump(content))
    return path


@pytest.mark.parametrize('remap', [['-r', '__node:=left_controller'],
                                   ['-r', '__ns:=/left'],
                                   ['-r', '__node:=right', '-r', '__ns:=/rig']])
def test_a_renamed_or_namespaced_controller_reads_the_shipped_file(ros_context, tmp_path, remap):
    from hydraulic_controllers.force_controller_node import ForceControllerNode

    path = _edited_copy(tmp_path, 'hydraulic_controllers', 'force_controller',
                        'reference_force_n', 321.0)
    node = ForceControllerNode(context=ros_context, use_global_arguments=False,
                               cli_args=['--ros-args', '--params-file', str(path), *remap])
    try:
        assert node.get_fully_qualified_name() != '/force_controller'
        assert node.get_parameter('reference_force_n').value == 321.0
        assert node._reference_n == 321.0                  # reached the node's config
    finally:
        node.destroy_node()


def test_a_namespaced_plant_reads_the_shipped_file(ros_context, tmp_path):
    from hydraulic_plant_sim.plant_sim_node import PlantSimNode

    path = _edited_copy(tmp_path, 'hydraulic_plant_sim', 'plant_sim', 'status_rate_hz', 7.0)
    node = PlantSimNode(context=ros_context, use_global_arguments=False,
                        cli_args=['--ros-args', '--params-file', str(path),
                                  '-p', 'mode:=lockstep', '-r', '__ns:=/bench_a'])
    try:
        assert node.get_fully_qualified_name() == '/bench_a/plant_sim'
        assert node.get_parameter('status_rate_hz').value == 7.0
    finally:
        node.on_shutdown()
        node.destroy_node()
