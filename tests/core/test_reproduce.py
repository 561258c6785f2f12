"""The ``reproduce`` driver on a fake source, and the sources' render() on synthetic metrics."""

from __future__ import annotations

import json
import re
import sys
import types
from pathlib import Path

import pytest

from hydraulic_scenarios import reproduce
from hydraulic_scenarios.reproduce import ReproduceError, rewrite_blocks

REPO_DOCS = Path(__file__).resolve().parents[2] / 'docs' / 'reproduction'
#: hydraulic_scenarios' executables (its setup.py console scripts), which RUNS may name.
SCENARIO_EXECUTABLES = set(re.findall(
    r"'(\w+) = hydraulic_scenarios\.",
    (Path(__file__).resolve().parents[2] / 'hydraulic_scenarios' / 'setup.py').read_text()))

PAGE = """# Fake source

Intro stays.

<!-- reproduce:table begin -->
old table
<!-- reproduce:table end -->

Between stays.

<!-- reproduce:note begin -->
<!-- reproduce:note end -->
Tail stays.
"""


def python_resolver(script_of: dict[str, str]):
    """Stands in for ``ros2 run``: each fake executable is a python -c script."""
    def resolve(package: str, executable: str) -> list[str]:
        assert package == 'hydraulic_scenarios'
        return [sys.executable, '-c', script_of[executable]]
    return resolve


@pytest.fixture
def fake_source(monkeypatch, tmp_path):
    """A source module ``fake`` whose one run writes {out}/metrics.json from its argument."""
    module = types.ModuleType('hydraulic_scenarios.reproduction.fake')
    module.RUNS = [['write_metrics', '{out}/metrics.json', '41.5']]

    def render(out_dir: Path) -> dict[str, str]:
        value = json.loads((out_dir / 'metrics.json').read_text())['value']
        return {'table': f'| value |\n|---|\n| {value} |', 'note': f'from {value}'}

    module.render = render
    monkeypatch.setitem(sys.modules, module.__name__, module)
    docs = tmp_path / 'docs'
    docs.mkdir()
    (docs / 'fake.md').write_text(PAGE)
    return module, docs


WRITE = ('import json, pathlib, sys; p = pathlib.Path(sys.argv[1]); '
         'p.parent.mkdir(parents=True, exist_ok=True); '
         'p.write_text(json.dumps({"value": float(sys.argv[2])}))')


def test_runs_then_rewrites_only_the_marked_blocks(fake_source, tmp_path):
    _, docs = fake_source
    out = tmp_path / 'out'
    page = reproduce.reproduce('fake', out, docs,
                               resolve=python_resolver({'write_metrics': WRITE}))
    text = page.read_text()
    assert (out / 'metrics.json').is_file()  # {out} was substituted
    assert 'old table' not in text and '| 41.5 |' in text and 'from 41.5' in text
    for kept in ('Intro stays.', 'Between stays.', 'Tail stays.'):
        assert kept in text
    assert text.count('<!-- reproduce:table begin -->') == 1
    # Idempotent: rendering again from the same runs changes nothing.
    assert rewrite_blocks(text, fake_source[0].render(out)) == text


def test_render_only_runs_nothing_and_needs_earlier_runs(fake_source, tmp_path):
    _, docs = fake_source
    never = python_resolver({})  # any run would raise KeyError
    with pytest.raises(ReproduceError, match='render-only'):
        reproduce.reproduce('fake', tmp_path / 'none', docs, render_only=True, resolve=never)
    assert (docs / 'fake.md').read_text() == PAGE
    (tmp_path / 'old').mkdir()
    (tmp_path / 'old' / 'metrics.json').write_text('{"value": 7}')
    reproduce.reproduce('fake', tmp_path / 'old', docs, render_only=True, resolve=never)
    assert '| 7 |' in (docs / 'fake.md').read_text()


def test_a_failing_run_stops_with_its_exit_code_and_leaves_the_page(fake_source, tmp_path):
    module, docs = fake_source
    module.RUNS = [['fails', 'x'], ['write_metrics', '{out}/metrics.json', '1']]
    resolve = python_resolver({'fails': 'import sys; sys.exit(3)', 'write_metrics': WRITE})
    with pytest.raises(ReproduceError, match=r'run 1/2 failed with exit code 3: fails x'):
        reproduce.reproduce('fake', tmp_path / 'out', docs, resolve=resolve)
    assert not (tmp_path / 'out' / 'metrics.json').exists()  # the second run never ran
    assert (docs / 'fake.md').read_text() == PAGE


def test_a_rendered_block_without_markers_is_an_error():
    with pytest.raises(ReproduceError, match='without markers in the page: extra'):
        rewrite_blocks(PAGE, {'table': 'a', 'note': 'b', 'extra': 'c'})


def test_a_marker_without_a_rendered_block_is_an_error():
    with pytest.raises(ReproduceError, match='marker.* without a rendered block: note'):
        rewrite_blocks(PAGE, {'table': 'a'})


def test_markers_out_of_order_are_an_error():
    broken = PAGE.replace('<!-- reproduce:note end -->', '<!-- reproduce:note begin -->')
    with pytest.raises(ReproduceError, match="block 'note'"):
        rewrite_blocks(broken, {'table': 'a', 'note': 'b'})


def test_an_unknown_source_is_one_line_and_exit_2(capsys, tmp_path):
    with pytest.raises(SystemExit) as exit_info:
        reproduce.main(['no_such_source', '--docs', str(tmp_path)])
    assert exit_info.value.code == 2
    error = capsys.readouterr().err
    assert error.count('\n') == 1 and "unknown source 'no_such_source'" in error
    assert 'conrad_jensen' in error and 'yaman_pwm' in error


def test_the_sources_are_the_pages_and_their_blocks_have_markers():
    docs = REPO_DOCS
    assert reproduce.find_docs_dir(docs.parent.parent) == docs
    for source in reproduce.known_sources():
        module = reproduce.load_source(source)
        text = (docs / f'{source}.md').read_text()
        assert reproduce._MARKER.search(text), f'{source}.md has no reproduce markers'
        for run in module.RUNS:
            assert run[0] in SCENARIO_EXECUTABLES and '{out}' in ' '.join(run), run


# --- render() of the sources on synthetic metrics.json ----------------------------------------

def _cj_result(strategy: str, pct: float, theory: float, settling_s: float | None) -> dict:
    return {'metrics': {
        'strategy': strategy,
        'scenario': {'sample_rate_hz': 1000.0, 'lockstep_command_delay_s': 0.0,
                     'reference_force_n': 500.0, 'disturbance_amplitude_m': 0.03,
                     'disturbance_frequency_hz': 1.0, 'step_duration_s': 1.0,
                     'disturbance_periods': 3},
        'step': {'reference': 500.0, 'settling_time_s': settling_s},
        # half peak-to-peak in N: 2.5 N per % is 0.5 x the amplitude's % of 500 N
        'disturbance': {'amplitude_pct_of_reference': pct, 'half_peak_to_peak': pct * 2.5}},
        'continuous_theory_pct': theory}


def test_conrad_jensen_render_from_synthetic_metrics(tmp_path):
    from hydraulic_scenarios.reproduction import conrad_jensen as cj
    figures = {'force_feedback': (120.0, 131.0, None), 'force_feedback_velocity_ff':
               (19.0, 5.7, None), 'state_feedback': (100.0, 120.0, 0.015),
               'state_feedback_integral': (2.5, 2.9, 0.021),
               'state_feedback_integral_velocity_ff': (0.4, 0.1, 0.021)}
    results = {s: _cj_result(s, *f) for s, f in figures.items()}
    for run in ('paper', 'networked', 'ff_no_load', 'ff_orifice'):
        (tmp_path / run).mkdir()
        (tmp_path / run / 'metrics.json').write_text(json.dumps(results))
    blocks = cj.render(tmp_path)
    assert set(blocks) == {'paper_conditions', 'networked', 'feedforward'}
    table = blocks['paper_conditions']
    assert '| 1 force_feedback | 120.00 | 60.00 | 131.00 | 130 | fit (gain) | +-25 % | yes |' \
        in table
    assert '| 2 force_feedback_velocity_ff | 19.00 |' in table and '**no**' in table
    assert 'command delay 0 ms' in table
    assert 'largest amplitude first: 1 > 3 > 2 > 4 > 5 - the paper\'s.' in table
    assert '| 19.00 | 9.50 | 0.40 | no |' in blocks['feedforward']


def test_conrad_jensen_render_says_when_the_order_differs(tmp_path):
    from hydraulic_scenarios.reproduction import conrad_jensen as cj
    results = {s: _cj_result(s, pct, 1.0, 0.02) for s, pct in zip(
        cj.STRATEGIES, (100.0, 19.0, 120.0, 3.8, 0.5))}
    assert cj._order(results) == ('Order of the strategies, largest amplitude first: '
                                  '3 > 1 > 2 > 4 > 5 (paper: 1 > 3 > 2 > 4 > 5).')


def _pulse_metrics(bands_um: dict[float, float], settle_s: float | None) -> dict:
    paper = {50.0: 120.0, 100.0: 80.0, 200.0: 50.0}
    return {'pulse': {'variants': {'paper_p': {'rows': [
        {'pulse_frequency_hz': f, 'band_um': band, 'paper_band_um': paper.get(f),
         'settling_time_s': settle_s} for f, band in bands_um.items()]}}}}


def _step_metrics(taus_s: dict[float, float | None]) -> dict:
    return {'step': {'rows': [
        {'pulse_frequency_hz': f, 'time_constant_s': tau,
         'in_paper_range': tau is not None and 0.065 <= tau <= 0.075, 'band_mm': 1.0,
         'paper_band_mm': {10.0: 6.0, 50.0: 1.5}.get(f)} for f, tau in taus_s.items()]}}


def test_yaman_render_from_synthetic_metrics(tmp_path):
    from hydraulic_scenarios.reproduction import yaman_pwm
    runs = {'identified': _pulse_metrics({10.0: 12000.0, 50.0: 1172.0, 100.0: 527.0,
                                          200.0: 215.0}, 0.07),
            'range_rated': _pulse_metrics({50.0: 1000.0, 100.0: 500.0, 200.0: 200.0}, None),
            'range_fitted': _pulse_metrics({50.0: 130.0, 100.0: 80.0, 200.0: 26.0}, 1.5),
            'identified_step': _step_metrics({10.0: 0.174, 50.0: 0.094}),
            'range_step': _step_metrics({10.0: None, 50.0: 0.072}),
            'range_fitted_single_rod': _pulse_metrics({50.0: 110.0, 100.0: 60.0, 200.0: 40.0},
                                                      0.3),
            'range_step_single_rod': _step_metrics({10.0: 0.101, 50.0: 0.099})}
    for run, metrics in runs.items():
        (tmp_path / run).mkdir()
        (tmp_path / run / 'metrics.json').write_text(json.dumps(metrics))
    blocks = yaman_pwm.render(tmp_path)
    assert set(blocks) == {'pulse', 'step'}
    lines = blocks['pulse'].splitlines()
    assert '| 12000 | 1172 (9.77x) | 527 (6.59x) | 215 (4.30x) | **no** | 0.07 / 0.07 / 0.07 |' \
        in lines[2]
    assert '| - | 1000 (8.33x) |' in lines[3] and 'never / never / never' in lines[3]
    assert '| 130 (1.08x) | 80 (1.00x) | 26 (0.52x) | yes | 1.50 / 1.50 / 1.50 |' in lines[4]
    assert 'single-rod' in lines[5] and \
        '| 110 (0.92x) | 60 (0.75x) | 40 (0.80x) | yes | 0.30 / 0.30 / 0.30 |' in lines[5]
    step = blocks['step']
    assert '| 50 Hz | 72.0 | yes | 1.00 (1.5) |' in step and '| not reached | no |' in step
    assert 'single-rod 445 / 318 mm^2 | prediction | 50 Hz | 99.0 | no |' in step


def test_outside_a_checkout_without_docs_is_one_line_and_exit_2(monkeypatch, capsys, tmp_path):
    # As on an apt install: no docs/reproduction above the current directory or the module.
    assert reproduce.find_docs_dir(tmp_path) in (None, REPO_DOCS)
    monkeypatch.setattr(reproduce, 'find_docs_dir', lambda start=None: None)
    with pytest.raises(SystemExit) as exit_info:
        reproduce.main(['conrad_jensen'])
    assert exit_info.value.code == 2
    error = capsys.readouterr().err
    assert error.count('\n') == 1 and '--docs DIR' in error
