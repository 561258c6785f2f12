"""`colcon test` runs the suite: pytest in hydraulic_scenarios' directory (colcon's cwd for
the package) collects ../tests with the options of the repository's pytest.ini, and colcon
runs it because the package declares its test dependency on pytest."""

from __future__ import annotations

import ast
import configparser
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
PACKAGE = REPO / 'hydraulic_scenarios'


def _section(path: Path, name: str) -> dict[str, str]:
    parser = configparser.ConfigParser()
    parser.read(path)
    return dict(parser[name])


def test_the_package_s_pytest_section_is_the_repository_s_with_the_suite_as_its_path():
    package = _section(PACKAGE / 'setup.cfg', 'tool:pytest')
    repository = _section(REPO / 'pytest.ini', 'pytest')
    assert (PACKAGE / package.pop('testpaths')).resolve() == REPO / repository.pop('testpaths')
    assert package == repository


def test_the_package_declares_pytest_as_its_test_dependency():
    # colcon_core.task.python.test.has_test_dependency reads extras_require['test'].
    tree = ast.parse((PACKAGE / 'setup.py').read_text())
    call = next(node for node in ast.walk(tree) if isinstance(node, ast.Call)
                and getattr(node.func, 'id', None) == 'setup')
    extras = next(keyword.value for keyword in call.keywords if keyword.arg == 'extras_require')
    assert ast.literal_eval(extras) == {'test': ['pytest']}
    assert '<test_depend>python3-pytest</test_depend>' in (PACKAGE / 'package.xml').read_text()
