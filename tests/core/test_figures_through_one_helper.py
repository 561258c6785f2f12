"""matplotlib's backend is chosen in one place: ``hydraulic_common.core.plotting``.

Every other module takes pyplot from :func:`~hydraulic_common.core.plotting.headless_pyplot`
(Agg, files only), so that no figure depends on whether a display exists and the choice is not
copied. The source tree is read (``ast``), nothing is imported.
"""

from __future__ import annotations

import ast
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
HELPER = REPO / 'hydraulic_common' / 'hydraulic_common' / 'core' / 'plotting.py'


def _sources():
    for top in sorted(REPO.iterdir()):
        if top.is_dir() and (top.name.startswith('hydraulic_') or top.name in (
                'stewart_observer', 'bench', 'scripts', 'tools', 'tests')):
            yield from sorted(top.rglob('*.py'))


def _backend_setups(path: Path) -> list[str]:
    found = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import) and any(a.name == 'matplotlib.pyplot'
                                                for a in node.names):
            found.append(f'{path.relative_to(REPO)}:{node.lineno}: import matplotlib.pyplot')
        elif isinstance(node, ast.ImportFrom) and node.module == 'matplotlib' \
                and any(a.name == 'pyplot' for a in node.names):
            found.append(f'{path.relative_to(REPO)}:{node.lineno}: from matplotlib import pyplot')
        elif isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute) \
                and node.func.attr in ('use', 'switch_backend') \
                and isinstance(node.func.value, ast.Name) \
                and node.func.value.id in ('matplotlib', 'plt', 'pyplot'):
            found.append(f'{path.relative_to(REPO)}:{node.lineno}: {node.func.value.id}.'
                         f'{node.func.attr}()')
    return found


def test_only_the_plotting_helper_sets_the_backend():
    offenders = [line for path in _sources() if path != HELPER
                 for line in _backend_setups(path)]
    assert offenders == [], 'use hydraulic_common.core.plotting.headless_pyplot():\n' + \
        '\n'.join(offenders)


def test_the_helper_is_found_by_the_check():
    assert _backend_setups(HELPER), 'the check does not see the helper\'s own set-up'
