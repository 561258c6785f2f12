"""Issue 31's figures against one ``make bench`` run and one kill storm, as a table.

    python -m bench.targets [out/bench/latest.json] [--storm out/bench/kill_storm/kill_storm.json]
                            [--write-docs]

Reads the bench's JSON (``bench.__main__``) and the storm's (``bench.kill_storm``; by default
the one inside the bench's result, else ``--storm``), prints a Markdown table - target, what
the run measured, met or missed - and with ``--write-docs`` writes it into docs/performance.md
(its ``targets:latest`` block): the verdicts are computed, never typed.
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

__all__ = ['issue31_targets', 'format_targets', 'main']

DOCS_PAGE = Path('docs/performance.md')


def _runs(bench: dict, loop: str, figure: str) -> list[float]:
    try:
        return [float(v) for v in bench['loops'][loop]['figures'][figure]['runs']]
    except (KeyError, TypeError):
        return []


def _median(bench: dict, loop: str, figure: str) -> float:
    try:
        return float(bench['loops'][loop]['figures'][figure]['median'])
    except (KeyError, TypeError):
        return math.nan


def _pct(values: list[float]) -> str:
    return ' / '.join(f'{100 * v:.2f}' for v in values) + ' %' if values else 'not measured'


def _every_run(bench: dict, loop: str, limit: float) -> tuple[str, str]:
    runs = _runs(bench, loop, 'stale_share')
    if not runs:
        return 'not measured', 'not measured'
    try:
        busy = bench['loops'][loop]['extra']['machine_busy_percent']['runs']
        machine = ' (machine ' + ' / '.join(f'{v:.0f}' for v in busy) + ' % busy)'
    except (KeyError, TypeError):
        machine = ''
    return _pct(runs) + machine, 'met' if max(runs) <= limit else 'missed'


def _ratio(bench: dict, loop: str, limit: float) -> tuple[str, str]:
    ours, naive = (_median(bench, loop, 'round_trip_p50_us'),
                   _median(bench, 'naive_rclpy', 'round_trip_p50_us'))
    if not (math.isfinite(ours) and math.isfinite(naive) and naive > 0):
        return 'not measured', 'not measured'
    ratio = ours / naive
    return (f'{ours:.1f} us against {naive:.1f} us: {ratio:.2f} x',
            'met' if ratio <= limit else 'missed')


def _storm_rows(storm: dict | None) -> list[tuple[str, str, str]]:
    publish = 'kill storm: publish() over 5 ms = 0 in >= 100 kills (goal: max < 2 ms)'
    gap = "kill storm: plant's longest gap around a kill <= 5 ms"
    entry = (storm or {}).get('configs', {}).get('loopback_udp')
    if not entry or 'plant' not in entry or 'publish' not in entry.get('plant', {}):
        return [(publish, 'not in this run', '-'), (gap, 'not in this run', '-')]
    kills = entry.get('kills_done', 0)
    plant, controller = entry['plant'], entry.get('controller', {})
    over = [plant['publish']['over_5ms'], controller.get('publish', {}).get('over_5ms', 0)]
    maxima = [plant['publish']['max_ms'], controller.get('publish', {}).get('max_ms', math.nan)]
    old = storm['configs'].get('shared_memory', {})
    old_max = max((old.get(node, {}).get('publish', {}).get('max_ms', math.nan)
                   for node in ('plant', 'controller')), default=math.nan)
    measured = (f'{kills} kills: plant {over[0]}, controller {over[1]}; max {maxima[0]:.1f} / '
                f'{maxima[1]:.1f} ms' + (f'; old configuration: max {old_max:.0f} ms'
                                         if math.isfinite(old_max) else ''))
    met = kills >= 100 and over == [0, 0]
    state = plant.get('state_gap', {})
    gap_text = (f'max {state.get("max_ms", math.nan):.1f} ms, median '
                f'{state.get("median_ms", math.nan):.2f} ms, '
                f'{state.get("kills_over_5ms", "?")} of {state.get("kills_measured", "?")} '
                f'kills over 5 ms')
    return [(publish, measured, 'met' if met else 'missed'),
            (gap, gap_text, 'met' if state.get('max_ms', math.inf) <= 5.0 else 'missed')]


def issue31_targets(bench: dict, storm: dict | None = None) -> list[tuple[str, str, str]]:
    """(target, measured, verdict) rows of issue 31's bench and storm figures."""
    storm = storm if storm is not None else bench.get('kill_storm')
    rows = [
        ('stale with the recorder <= 2 %, separate, every run',
         *_every_run(bench, 'graph_recorder_on', 0.02)),
        ('stale with the recorder <= 2 %, composed, every run',
         *_every_run(bench, 'composed_recorder_on', 0.02)),
        ('stale without it <= 0.5 %, separate, every run',
         *_every_run(bench, 'graph_recorder_off', 0.005)),
        ('stale without it <= 0.2 %, composed, every run',
         *_every_run(bench, 'composed_recorder_off', 0.002)),
        ('round trip p50 separate <= 0.8 x naive', *_ratio(bench, 'graph_recorder_off', 0.8)),
        ('round trip p50 composed <= 0.4 x naive', *_ratio(bench, 'composed_recorder_off', 0.4)),
    ]
    return rows + _storm_rows(storm)


def format_targets(rows: list[tuple[str, str, str]]) -> str:
    lines = ['| target | this run | |', '|---|---|---|']
    lines += [f'| {target} | {measured} | {verdict} |' for target, measured, verdict in rows]
    return '\n'.join(lines)


def _head(bench: dict, storm: dict | None) -> str:
    settings = bench.get('settings', {})
    started = bench.get('machine', {}).get('started') or bench.get('started', '?')
    storm_when = (storm or {}).get('started')
    return (f'Written by `python -m bench.targets` from the bench run of {started} '
            f'({settings.get("repeats", "?")} repeats of {settings.get("duration_s", "?")} s)'
            + (f' and the kill storm of {storm_when}' if storm_when else '') + ':')


def write_docs(bench: dict, storm: dict | None, page: Path = DOCS_PAGE) -> Path:
    from hydraulic_common.core.atomic_file import write_atomically
    from hydraulic_scenarios.reproduce import rewrite_blocks

    storm = storm if storm is not None else bench.get('kill_storm')
    block = _head(bench, storm) + '\n\n' + format_targets(issue31_targets(bench, storm))
    write_atomically(page, rewrite_blocks(page.read_text(), {'latest': block}, kind='targets'))
    return page


def main(argv: list[str] | None = None) -> int:
    from hydraulic_common.core.cli import ArgumentParser

    parser = ArgumentParser(prog='bench.targets', description=__doc__.split('\n\n')[0])
    parser.add_argument('bench', nargs='?', type=Path, default=Path('out/bench/latest.json'))
    parser.add_argument('--storm', type=Path, default=None,
                        help="a kill storm's JSON (default: the bench's own storm, if it ran)")
    parser.add_argument('--write-docs', action='store_true')
    args = parser.parse_args(argv)
    try:
        bench = json.loads(args.bench.read_text())
        storm = json.loads(args.storm.read_text()) if args.storm else None
    except (OSError, json.JSONDecodeError) as error:
        parser.error(str(error))
    print(format_targets(issue31_targets(bench, storm)))
    if args.write_docs:
        print(f'wrote {write_docs(bench, storm)}', file=sys.stderr)
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
