"""Every ``<pkg>.core`` imports without ROS: no rclpy, no message packages.

Each core package, with all its submodules, is imported in a fresh interpreter with the source
directories first on PYTHONPATH (the installed copies stay behind them, so a core that did
import rclpy or our messages would succeed in importing them - and be caught here).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
SOURCE_DIRS = [REPO / name for name in ('hydraulic_models', 'hydraulic_common',
                                        'hydraulic_plant_sim', 'hydraulic_controllers',
                                        'stewart_observer', 'hydraulic_recording',
                                        'hydraulic_identification', 'hydraulic_scenarios')]
# hydraulic_models is ROS-free as a whole; the other packages keep their numerics in core/,
# hydraulic_recording its bag I/O in bag/.
CORE_PACKAGES = ['hydraulic_models', 'hydraulic_common.core', 'hydraulic_plant_sim.core',
                 'hydraulic_controllers.core', 'stewart_observer.core', 'hydraulic_recording.bag',
                 'hydraulic_identification.core', 'hydraulic_scenarios.core']
FORBIDDEN_PREFIXES = ('rclpy', 'rcl_interfaces', 'hydraulic_interfaces', 'builtin_interfaces',
                      'std_msgs', 'diagnostic_msgs')

_PROBE = r'''
import importlib, json, pkgutil, sys
package = importlib.import_module(sys.argv[1])
imported = [package.__name__]
for info in pkgutil.walk_packages(package.__path__, package.__name__ + '.'):
    importlib.import_module(info.name)
    imported.append(info.name)
print(json.dumps({'file': package.__file__, 'imported': imported, 'modules': sorted(sys.modules)}))
'''


def _forbidden(module: str) -> bool:
    return any(module == prefix or module.startswith(prefix + '.') or
               module.startswith(prefix + '_') for prefix in FORBIDDEN_PREFIXES)


def _start_fresh_interpreter(package: str) -> subprocess.Popen:
    env = dict(os.environ)
    env['PYTHONPATH'] = os.pathsep.join(
        [str(path) for path in SOURCE_DIRS] + ([env['PYTHONPATH']] if env.get('PYTHONPATH')
                                               else []))
    return subprocess.Popen([sys.executable, '-c', _PROBE, package], env=env, cwd=REPO,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


@pytest.fixture(scope='module')
def fresh_imports():
    """Every core package imported, each in an interpreter of its own, all at once (the
    imports take seconds each): package -> (exit code, stdout, stderr)."""
    processes = {package: _start_fresh_interpreter(package) for package in CORE_PACKAGES}
    results = {}
    try:
        for package, process in processes.items():
            stdout, stderr = process.communicate(timeout=120)
            results[package] = (process.returncode, stdout, stderr)
    finally:
        for process in processes.values():
            if process.poll() is None:
                process.kill()
                process.wait()
    return results


def _import_in_fresh_interpreter(fresh_imports, package: str) -> dict:
    returncode, stdout, stderr = fresh_imports[package]
    assert returncode == 0, f'importing {package} failed:\n{stderr}'
    return json.loads(stdout.strip().splitlines()[-1])


def test_forbidden_module_filter_catches_ros_modules_and_spares_others() -> None:
    assert all(_forbidden(name) for name in ('rclpy', 'rclpy.node', 'rclpy._rclpy_pybind11',
                                             'std_msgs.msg', 'hydraulic_interfaces.msg',
                                             'builtin_interfaces', 'rcl_interfaces.srv'))
    assert not any(_forbidden(name) for name in ('numpy', 'scipy.signal', 'rosbags.typesys',
                                                 'hydraulic_models.stewart'))


@pytest.mark.parametrize('package', CORE_PACKAGES)
def test_core_package_and_its_submodules_import_without_ros(fresh_imports, package: str) -> None:
    report = _import_in_fresh_interpreter(fresh_imports, package)
    top = package.split('.')[0]
    # The source tree was tested, not an installed copy.
    assert Path(report['file']).resolve().is_relative_to(REPO / top / package.replace('.', '/'))
    leaked = [name for name in report['modules'] if _forbidden(name)]
    assert leaked == [], f'{package} (modules {report["imported"]}) pulled in {leaked}'
