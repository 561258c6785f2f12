"""Broken bags: every reader path gives one BagError naming the file, never a traceback or a
half-written result (corpus: tests/bag_corpus.py)."""

from __future__ import annotations

import json

import pytest
from bag_corpus import MAY_READ, RANDOM_FLIPS, broken_bags, content_variants, write_run_bag

from hydraulic_common.core.atomic_file import atomic_output, write_atomically
from hydraulic_common.core.topics import ACTUATOR_STATE, VALVE_COMMAND, recorded
from hydraulic_identification import crane_identify_bag
from hydraulic_identification.core.crane_bag import load_crane_experiment
from hydraulic_recording import salvage_bag
from hydraulic_recording.bag import BagError, read_bag, reports_bag_errors
from hydraulic_scenarios.core.force_run_analysis import load_force_run
from hydraulic_scenarios.core.pwm_run_analysis import load_pwm_run
from hydraulic_scenarios.core.stewart_run_analysis import analyse_stewart_run, \
    load_stewart_run

LOADERS = {
    'force': load_force_run,
    'pwm': load_pwm_run,
    'stewart': lambda path: analyse_stewart_run(load_stewart_run(path)),
    'crane': load_crane_experiment,
}
STRUCTURAL = ['truncated_half', 'truncated_tail', 'truncated_to_magic', 'head_zeroed',
              'summary_flipped', 'storage_file_empty', 'storage_file_missing', 'no_metadata',
              'metadata_empty', 'metadata_garbage', 'metadata_truncated', 'metadata_flipped',
              'empty_dir', 'empty_file', 'text_file', 'missing_path', 'chunk_flipped',
              *RANDOM_FLIPS, *sorted(MAY_READ)]
CONTENT = ['wrong_topic_type', 'missing_topic', 'empty_topic', 'non_finite']


@pytest.fixture(scope='module')
def corpus(tmp_path_factory):
    """analysis -> {'good': bag, damage name: bag}."""
    out = {}
    for analysis in LOADERS:
        root = tmp_path_factory.mktemp(analysis)
        good = write_run_bag(root / 'good', analysis)
        out[analysis] = {'good': good, **broken_bags(good, root / 'broken'),
                         **content_variants(analysis, root / 'content')}
    return out


def _assert_names_the_file(error: BagError, path) -> None:
    assert str(path) in str(error), str(error)
    assert '\n' not in str(error)


@pytest.mark.parametrize('analysis', list(LOADERS))
def test_the_good_bag_of_the_corpus_loads(corpus, analysis):
    # The damage, not the generated run, is what the other tests see failing.
    assert LOADERS[analysis](corpus[analysis]['good'])


@pytest.mark.parametrize('damage', STRUCTURAL + CONTENT)
@pytest.mark.parametrize('analysis', list(LOADERS))
def test_every_loader_gives_one_bag_error_naming_the_file(corpus, analysis, damage):
    path = corpus[analysis][damage]
    if damage in MAY_READ:
        try:
            LOADERS[analysis](path)
        except BagError as error:
            _assert_names_the_file(error, path)
        return
    with pytest.raises(BagError) as caught:
        LOADERS[analysis](path)
    _assert_names_the_file(caught.value, path)


def test_the_errors_say_what_is_wrong(corpus):
    bags = corpus['force']
    expected = {'missing_path': 'no such bag', 'empty_dir': 'no metadata.yaml',
                'no_metadata': 'salvage_bag', 'truncated_half': 'truncated or corrupt',
                'wrong_topic_type': 'expected hydraulic_interfaces/msg/ActuatorState',
                'missing_topic': 'has no topic /valve_command',
                'empty_topic': 'no messages on /actuator_state',
                'non_finite': 'non-finite value(s) in /actuator_state.force',
                'text_file': 'not a rosbag2 bag'}
    for damage, phrase in expected.items():
        with pytest.raises(BagError) as caught:
            load_force_run(bags[damage])
        assert phrase in str(caught.value), (damage, str(caught.value))


def test_read_bag_without_types_accepts_any_type_but_not_a_missing_topic(corpus):
    bag = corpus['force']['wrong_topic_type']
    contents = read_bag(bag, [recorded(ACTUATOR_STATE)])
    assert contents.messages[recorded(ACTUATOR_STATE)][0].data == 'sample 0'
    assert contents.timestamps[recorded(ACTUATOR_STATE)][:2] == [0, 1_000_000]
    assert read_bag(corpus['force']['empty_topic'], [recorded(ACTUATOR_STATE)],
                    require_messages=False).messages[recorded(ACTUATOR_STATE)] == []
    # No topics asked for: the bag is opened (and so checked), no message read.
    assert read_bag(bag, []).messages == {}


def _one_line(capsys, program: str) -> str:
    captured = capsys.readouterr()
    lines = [line for line in captured.err.splitlines() if line.strip()]
    assert len(lines) == 1, captured.err
    assert 'Traceback' not in captured.err
    assert lines[0].startswith(f'{program}: ')
    return lines[0]


@pytest.mark.parametrize('damage', STRUCTURAL + CONTENT)
def test_identify_bag_exits_2_with_one_line_and_writes_nothing(corpus, damage, tmp_path,
                                                                 capsys):
    path = corpus['crane'][damage]
    out = tmp_path / 'out'
    code = crane_identify_bag.main([str(path), '--out', str(out), '--no-figures'])
    if damage in MAY_READ and code == 0:
        assert json.loads((out / 'identification.json').read_text())
        return
    assert code == 2
    assert str(path) in _one_line(capsys, 'crane_identify_bag')
    assert not out.exists()


@pytest.mark.parametrize('damage', STRUCTURAL)
def test_salvage_bag_recovers_or_refuses_in_one_line(corpus, damage, tmp_path, capsys):
    path = corpus['force'][damage]
    target = tmp_path / 'salvaged'
    code = salvage_bag.main([str(path), '--out', str(target)])
    if code == 0:
        # What it recovered is a complete bag of intact chunks (damaged ones are left out):
        # it opens, and every CRC holds; only a topic may be missing (its chunk was damaged).
        assert (target / 'metadata.yaml').is_file()
        read_bag(target, [], require_messages=False)
        try:
            read_bag(target, [recorded(ACTUATOR_STATE)], require_messages=False)
        except BagError as error:
            assert 'has no topic /actuator_state' in str(error), str(error)
        return
    assert code == 2
    assert _one_line(capsys, 'salvage_bag')
    assert not target.exists()


def test_salvage_of_a_truncated_mcap_keeps_the_complete_chunks(corpus, tmp_path):
    target = tmp_path / 'salvaged'
    assert salvage_bag.main([str(corpus['force']['truncated_tail']), '--out', str(target)]) == 0
    messages = read_bag(target, [recorded(ACTUATOR_STATE), recorded(VALVE_COMMAND)]).messages
    # The cut took the end of the summary: the one chunk of the good bag's 400 samples is
    # intact and kept whole. (Cuts into a chunk: test_bag_salvage.py.)
    assert len(messages[recorded(ACTUATOR_STATE)]) == len(messages[recorded(VALVE_COMMAND)]) == 400


def test_atomic_output_leaves_no_half_written_file(tmp_path):
    path = tmp_path / 'result.json'
    write_atomically(path, '{"old": true}\n')
    with pytest.raises(RuntimeError):
        with atomic_output(path) as tmp:
            tmp.write_text('{"half": ')
            raise RuntimeError('crashed half-way')
    assert path.read_text() == '{"old": true}\n'
    assert sorted(p.name for p in tmp_path.iterdir()) == ['result.json']
    with atomic_output(path) as tmp:
        tmp.write_text('{"new": true}\n')
    assert path.read_text() == '{"new": true}\n'
    assert sorted(p.name for p in tmp_path.iterdir()) == ['result.json']


def test_reports_bag_errors_makes_one_line_and_exit_2(capsys):
    @reports_bag_errors('tool', KeyError)
    def main(error=None) -> int:
        if error is not None:
            raise error
        return 0

    assert main() == 0
    assert main(BagError('/some/bag cannot be read:\n  line 2')) == 2
    assert _one_line(capsys, 'tool') == 'tool: /some/bag cannot be read: line 2'
    assert main(KeyError('k')) == 2
    assert _one_line(capsys, 'tool') == "tool: 'k'"
    with pytest.raises(ValueError):
        main(ValueError('not ours: a bug shows its traceback'))


#: scenario -> (its module's run function that returns the bag, main's arguments): the run is
#: replaced by one that "recorded" a damaged bag, so main meets it where a real run's bag is.
SCENARIO_MAINS = {
    'force': ('run_force_scenario', ['--strategy', 'force_feedback', '--no-static-check']),
    'pwm': ('run_pwm_graph', ['--study', 'pulse', '--pulse-frequencies', '50']),
    'stewart': ('run_stewart_scenario', ['--duration', '1.0']),
}


@pytest.mark.parametrize('damage', ['truncated_half', 'metadata_garbage', 'missing_topic',
                                    'non_finite'])
@pytest.mark.parametrize('analysis', list(SCENARIO_MAINS))
def test_a_scenario_that_meets_a_bad_bag_exits_2_with_one_line_naming_it(
        corpus, analysis, damage, monkeypatch, tmp_path, capsys):
    import importlib

    from hydraulic_scenarios.scenario_runner import ScenarioRun

    module = importlib.import_module(f'hydraulic_scenarios.{analysis}_scenario')
    function, arguments = SCENARIO_MAINS[analysis]
    bad = corpus[analysis][damage]
    ran = []

    def recorded_a_bad_bag(spec, out_dir, *args, **kwargs):
        ran.append(out_dir)
        return bad if function == 'run_pwm_graph' else ScenarioRun(out_dir, bad, {}, 0.0)

    monkeypatch.setattr(module, function, recorded_a_bad_bag)
    out = tmp_path / 'out'
    code = module.main(['--out', str(out), '--no-progress', *arguments])
    assert ran, f'{analysis}_scenario never reached its run'
    assert code == 2
    assert str(bad) in _one_line(capsys, f'{analysis}_scenario')
    assert not (out / 'metrics.json').exists()
