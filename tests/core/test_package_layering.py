"""The packages' dependencies point one way, and no module imports itself round a cycle.

Layers, bottom to top (a package may import only packages of a lower layer, never one beside
or above it):

0. ``hydraulic_interfaces`` - messages (generated code)
1. ``hydraulic_models`` - the source papers' constants and models, ROS-free
2. ``hydraulic_common`` - plumbing every node shares
3. ``hydraulic_plant_sim``, ``stewart_observer``, ``hydraulic_recording`` (bags; knows no
   system)
4. ``hydraulic_identification`` - reads its bags through ``hydraulic_recording``;
   ``hydraulic_controllers`` - may run the observer in-process (``stewart_controller``)
5. ``hydraulic_scenarios`` - experiments through the graph, their analyses
6. ``bench``

Every import counts, also one inside a function: a lazy import still makes the modules depend
on each other. The source tree is read (``ast``), nothing is imported.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]

LAYERS = {
    'hydraulic_interfaces': 0,
    'hydraulic_models': 1,
    'hydraulic_common': 2,
    'hydraulic_plant_sim': 3,
    'stewart_observer': 3,
    'hydraulic_recording': 3,
    'hydraulic_identification': 4,
    'hydraulic_controllers': 4,
    'hydraulic_scenarios': 5,
    'bench': 6,
}


def module_files(repo: Path, packages) -> dict[str, Path]:
    """Dotted module name -> source file, for the Python packages of ``repo``."""
    modules = {}
    for package in packages:
        # An ament_python package keeps its module in <package>/<package>/; bench is a plain one.
        root = repo / package / package if (repo / package / package).is_dir() else repo / package
        if not root.is_dir():
            continue
        for path in sorted(root.rglob('*.py')):
            parts = list(path.relative_to(root.parent).with_suffix('').parts)
            if parts[-1] == '__init__':
                parts.pop()
            modules['.'.join(parts)] = path
    return modules


def imported_modules(path: Path, module: str, known: set[str]) -> set[str]:
    """The project modules ``module`` imports (anywhere in the file), resolved to modules."""
    tree = ast.parse(path.read_text(), filename=str(path))
    package = module if path.name == '__init__.py' else module.rpartition('.')[0]
    found = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            candidates = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ''
            if node.level:
                anchor = package.split('.')
                anchor = anchor[:len(anchor) - (node.level - 1)]
                base = '.'.join(anchor + ([base] if base else []))
            candidates = [f'{base}.{alias.name}' for alias in node.names] + [base]
        else:
            continue
        for name in candidates:
            # The deepest project module the name denotes (a name imported from a module is
            # not a module itself).
            while name and name not in known and name.split('.')[0] in LAYERS:
                name = name.rpartition('.')[0]
            if name in known and name != module:
                found.add(name)
                break
    return found


def import_graph(repo: Path) -> dict[str, set[str]]:
    modules = module_files(repo, LAYERS)
    known = set(modules)
    return {module: imported_modules(path, module, known) for module, path in modules.items()}


def layering_violations(graph: dict[str, set[str]]) -> list[str]:
    out = []
    for module, targets in sorted(graph.items()):
        source = module.split('.')[0]
        for target in sorted(targets):
            package = target.split('.')[0]
            if package != source and LAYERS[package] >= LAYERS[source]:
                out.append(f'{module} (layer {LAYERS[source]}) imports {target} '
                           f'(layer {LAYERS[package]})')
    return out


def import_cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components of more than one module (Tarjan), each sorted."""
    index, low, on_stack, stack, cycles = {}, {}, set(), [], []

    def visit(node: str) -> None:
        index[node] = low[node] = len(index)
        stack.append(node)
        on_stack.add(node)
        for target in graph.get(node, ()):
            if target not in index:
                visit(target)
                low[node] = min(low[node], low[target])
            elif target in on_stack:
                low[node] = min(low[node], index[target])
        if low[node] == index[node]:
            component = []
            while True:
                member = stack.pop()
                on_stack.discard(member)
                component.append(member)
                if member == node:
                    break
            if len(component) > 1:
                cycles.append(sorted(component))

    for node in sorted(graph):
        if node not in index:
            visit(node)
    return sorted(cycles)


@pytest.fixture(scope='module')
def graph() -> dict[str, set[str]]:
    return import_graph(REPO)


def test_every_python_package_of_the_repository_has_a_layer() -> None:
    packages = {path.parent.name for path in REPO.glob('*/package.xml')}
    assert packages <= set(LAYERS), f'no layer for {sorted(packages - set(LAYERS))}'


def test_no_package_imports_one_beside_or_above_it(graph) -> None:
    assert len(graph) > 50, 'the source tree was not found'
    assert layering_violations(graph) == []


def test_no_import_cycle(graph) -> None:
    assert import_cycles(graph) == []


def test_plant_sim_imports_nothing_of_the_observer(graph) -> None:
    # The Stewart plant and the observer share hydraulic_models.stewart, not each other.
    assert not any(target.startswith('stewart_observer') for module, targets in graph.items()
                   if module.startswith('hydraulic_plant_sim') for target in targets)


def test_recording_knows_no_system(graph) -> None:
    # Bags are recorded and read for every system alike: what pairs one system's topics goes
    # beside that system's analysis (identification, scenarios), not into the recording package.
    used = {target.split('.')[0] for module, targets in graph.items()
            if module.startswith('hydraulic_recording') for target in targets}
    assert used <= {'hydraulic_recording', 'hydraulic_common', 'hydraulic_interfaces'}, used


def test_no_scenario_lives_in_identification() -> None:
    modules = module_files(REPO, ['hydraulic_identification'])
    assert not [name for name in modules if 'scenario' in name or 'run_analysis' in name]


def test_checker_finds_a_cycle_and_an_upward_import(tmp_path) -> None:
    package = tmp_path / 'hydraulic_common' / 'hydraulic_common'
    package.mkdir(parents=True)
    (package / '__init__.py').write_text('')
    (package / 'a.py').write_text('def f():\n    from hydraulic_common import b\n')
    (package / 'b.py').write_text('from hydraulic_common.a import f\n'
                                  'from hydraulic_scenarios.runner import run\n')
    scenarios = tmp_path / 'hydraulic_scenarios' / 'hydraulic_scenarios'
    scenarios.mkdir(parents=True)
    (scenarios / '__init__.py').write_text('')
    (scenarios / 'runner.py').write_text('from . import other\nrun = 1\n')
    (scenarios / 'other.py').write_text('from .runner import run\n')
    graph = import_graph(tmp_path)
    assert graph['hydraulic_common.b'] == {'hydraulic_common.a', 'hydraulic_scenarios.runner'}
    assert import_cycles(graph) == [['hydraulic_common.a', 'hydraulic_common.b'],
                                    ['hydraulic_scenarios.other', 'hydraulic_scenarios.runner']]
    assert layering_violations(graph) == [
        'hydraulic_common.b (layer 2) imports hydraulic_scenarios.runner (layer 5)']


def test_every_package_xml_lists_the_project_packages_its_code_imports(graph) -> None:
    import xml.etree.ElementTree as ElementTree

    missing = {}
    for package_xml in sorted(REPO.glob('*/package.xml')):
        package = package_xml.parent.name
        declared = {element.text for element in ElementTree.parse(package_xml).getroot()
                    if element.tag in ('depend', 'exec_depend', 'build_depend')}
        used = {target.split('.')[0] for module, targets in graph.items()
                if module.split('.')[0] == package for target in targets} - {package}
        if used - declared:
            missing[package] = sorted(used - declared)
    assert missing == {}


#: Third-party modules -> the rosdep key a package.xml declares for them (None: no key exists,
#: requirements.txt installs it). ROS packages are declared under their own names.
ROSDEP_KEYS = {'numpy': 'python3-numpy', 'scipy': 'python3-scipy',
               'matplotlib': 'python3-matplotlib', 'rosbags': 'python3-rosbags-pip',
               'ruamel': 'python3-ruamel.yaml', 'yaml': 'python3-yaml', 'mcap': None,
               'zstandard': None}
ROS_PACKAGES = {'rclpy', 'rcl_interfaces', 'builtin_interfaces', 'std_msgs', 'std_srvs',
                'rosgraph_msgs', 'sensor_msgs', 'geometry_msgs', 'diagnostic_msgs',
                'ament_index_python'}


def third_party_imports(package: str) -> set[str]:
    import sys

    found = set()
    for module, path in module_files(REPO, [package]).items():
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                names = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module and not node.level:
                names = [node.module]
            else:
                continue
            found |= {name.split('.')[0] for name in names}
    return found - set(sys.stdlib_module_names) - set(LAYERS) - {'__future__'}


def test_every_package_xml_declares_the_libraries_its_code_imports() -> None:
    import xml.etree.ElementTree as ElementTree

    requirements = (REPO / 'requirements.txt').read_text()
    problems = []
    for package_xml in sorted(REPO.glob('*/package.xml')):
        package = package_xml.parent.name
        declared = {element.text for element in ElementTree.parse(package_xml).getroot()
                    if element.tag in ('depend', 'exec_depend')}
        for name in sorted(third_party_imports(package)):
            if name in ROS_PACKAGES:
                key = name
            elif name in ROSDEP_KEYS:
                key = ROSDEP_KEYS[name]
            else:
                problems.append(f'{package} imports {name}: no rosdep key known to this test')
                continue
            if key is None:
                if f'\n{name}==' not in '\n' + requirements:
                    problems.append(f'{package} imports {name}, which no key covers and '
                                    'requirements.txt does not pin')
            elif key not in declared:
                problems.append(f'{package}/package.xml lacks <exec_depend>{key}</exec_depend>')
    assert problems == []


def test_no_package_xml_lists_a_dependency_twice() -> None:
    import xml.etree.ElementTree as ElementTree

    for package_xml in sorted(REPO.glob('*/package.xml')):
        entries = [(element.tag, element.text)
                   for element in ElementTree.parse(package_xml).getroot()
                   if element.tag.endswith('depend')]
        assert len(entries) == len(set(entries)), package_xml
