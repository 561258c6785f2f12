"""The bench's one table, from the result dictionary ``python -m bench`` writes as JSON."""

from __future__ import annotations

import math

__all__ = ['format_report']

# (figure key, label, unit, better): 'low' or 'high' is better; ratios are ours / baseline.
_LOOP_ROWS = (
    ('rate_ratio', 'rate / 1000 Hz', '', 'high'),
    ('skipped_share', 'samples skipped', '%', 'low'),
    ('period_error_p50_us', '|period error| p50', 'us', 'low'),
    ('period_error_p99_us', '|period error| p99', 'us', 'low'),
    ('period_error_p999_us', '|period error| p99.9', 'us', 'low'),
    ('period_error_max_us', '|period error| max', 'us', 'low'),
    ('long_interval_share', 'intervals > 2 periods', '%', 'low'),
    ('round_trip_p50_us', 'round trip p50', 'us', 'low'),
    ('round_trip_p99_us', 'round trip p99', 'us', 'low'),
    ('round_trip_max_us', 'round trip max', 'us', 'low'),
    ('stale_share', 'stale-command steps', '%', 'low'),
    ('unanswered_share', 'samples never answered', '%', 'low'),
)
_COLUMNS = (('graph_recorder_on', 'ours+rec'), ('graph_recorder_off', 'ours'),
            ('composed_recorder_on', 'comp+rec'), ('composed_recorder_off', 'composed'),
            ('graph_skip', 'ours,skip'), ('naive_rclpy', 'naive'), ('udp', 'udp'),
            ('sleep_floor', 'floor'))
# Ratio columns (ours / baseline): with the recorder (the issue's target setting) and without
# it (like for like: the baselines record nothing).
_RATIOS = (('graph_recorder_on', 'naive_rclpy', 'rec/naive'),
           ('graph_recorder_off', 'naive_rclpy', 'ours/naive'),
           ('composed_recorder_on', 'naive_rclpy', 'c+rec/naive'),
           ('composed_recorder_off', 'naive_rclpy', 'comp/naive'),
           ('graph_recorder_on', 'udp', 'rec/udp'))
_TARGETS = {'rate_ratio': '>=0.999', 'period_error_p99_us': '<=100', 'round_trip_p50_us': '<=300',
            'round_trip_p99_us': '<=800', 'stale_share': '<=0.1'}


def _number(value: float, unit: str = '') -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return '-'
    if unit == '%':
        return f'{100 * value:.2f}'
    if abs(value) >= 1000:
        return f'{value:.0f}'
    if abs(value) >= 10:
        return f'{value:.1f}'
    return f'{value:.3g}' if unit == '' else f'{value:.2f}'


def _ratio(ours: float, base: float) -> str:
    if any(v is None or math.isnan(v) for v in (ours, base)) or base == 0:
        return '-'
    return f'{ours / base:.2f}'


def _loops_table(result: dict) -> list[str]:
    loops = result['loops']
    median = {name: {key: entry['median'] for key, entry in loops[name]['figures'].items()}
              for name in loops}
    spread = {name: {key: (entry['min'], entry['max'])
                     for key, entry in loops[name]['figures'].items()} for name in loops}
    header = (f'{"realtime loop, median of runs":30s} {"unit":>4s} {"target":>8s} '
              + ' '.join(f'{label:>9s}' for _n, label in _COLUMNS)
              + ''.join(f' {label:>10s}' for _o, _b, label in _RATIOS)
              + f'  {"ours+rec range":>17s}')
    lines = [header, '-' * len(header)]
    for key, label, unit, _better in _LOOP_ROWS:
        values = [median.get(name, {}).get(key, math.nan) for name, _l in _COLUMNS]
        low, high = spread.get('graph_recorder_on', {}).get(key, (math.nan, math.nan))
        ratios = [_ratio(median.get(ours, {}).get(key, math.nan),
                         median.get(base, {}).get(key, math.nan)) for ours, base, _l in _RATIOS]
        lines.append(
            f'{label:30s} {unit:>4s} {_TARGETS.get(key, ""):>8s} '
            + ' '.join(f'{_number(v, unit):>9s}' for v in values)
            + ''.join(f' {ratio:>10s}' for ratio in ratios)
            + f'  {_number(low, unit):>8s}..{_number(high, unit)}')
    cpu_parts = []
    for name, label in _COLUMNS:
        if name not in loops:
            continue
        cpu = loops[name]['cpu_percent_median']
        if cpu:
            cpu_parts.append(f'{label}: ' + ', '.join(f'{process} {value:.1f}'
                                                       for process, value in cpu.items()))
    lines.append('CPU % of one core (median): ' + '; '.join(cpu_parts))
    machine_parts = []
    for name, label in _COLUMNS:
        extra = loops.get(name, {}).get('extra', {})
        if 'machine_busy_percent' in extra:
            busy = '/'.join(f'{v:.0f}' for v in extra['machine_busy_percent']['runs'])
            steal = max(extra['machine_steal_percent']['runs'])
            machine_parts.append(f'{label} {busy} (steal <= {steal:.1f})')
    if machine_parts:
        lines.append('machine busy % of all CPUs, run by run: ' + '; '.join(machine_parts))
    lines.extend(_wins_against_naive(loops))
    for name, label in (('graph_recorder_on', 'separate'), ('composed_recorder_on', 'composed')):
        recorder_runs = loops.get(name, {}).get('recorder', [])
        if recorder_runs:
            parts = []
            for topic in recorder_runs[0]:
                lost = [max(0, run[topic]['expected'] - run[topic]['written'])
                        for run in recorder_runs]
                expected = [run[topic]['expected'] for run in recorder_runs]
                parts.append(f'{topic} {sum(lost)}/{sum(expected)}')
            lines.append(f'recorder lost/expected (all runs, {label}): ' + ', '.join(parts))
    return lines


def _disturbance_lines(disturbance: dict) -> list[str]:
    """Realtime force amplitude (median of runs, range) beside the lockstep figure."""
    lockstep = disturbance['lockstep']['amplitude_pct']
    lines = ['Conrad & Jensen disturbance (strategy 4 state_feedback_integral, 500 N, 0.03 m at '
             f'1 Hz): force amplitude, % of 500 N; lockstep {lockstep:.3f}']
    for layout in ('separate', 'composed'):
        runs = disturbance.get(f'realtime_{layout}', [])
        if not runs:
            continue
        values = sorted(run['amplitude_pct'] for run in runs)
        median = values[len(values) // 2] if len(values) % 2 else \
            0.5 * (values[len(values) // 2 - 1] + values[len(values) // 2])
        unanswered = sum(run['unanswered_samples'] for run in runs)
        missing = sum(run['missing_samples'] for run in runs)
        lines.append(f'  realtime {layout:9s} {median:.3f} (runs {values[0]:.3f}..{values[-1]:.3f}'
                     f'; {median / lockstep - 1.0:+.1%} vs lockstep; samples unanswered '
                     f'{unanswered}, missing from the bag {missing}, all runs)')
    return lines


# The figures ours must beat the naive loop on, compared run by run (the repeats are
# interleaved, so run i of each loop saw the same machine).
_WIN_KEYS = (('rate_ratio', 'rate', 'high'), ('period_error_p99_us', 'period p99', 'low'),
             ('round_trip_p99_us', 'round trip p99', 'low'))


def _wins_against_naive(loops: dict) -> list[str]:
    if 'naive_rclpy' not in loops:
        return []
    naive = loops['naive_rclpy']['figures']
    lines = []
    for name, label in (('graph_recorder_off', 'ours'), ('graph_recorder_on', 'ours+rec'),
                        ('composed_recorder_off', 'composed'),
                        ('composed_recorder_on', 'comp+rec')):
        if name not in loops:
            continue
        parts = []
        for key, what, better in _WIN_KEYS:
            pairs = list(zip(loops[name]['figures'][key]['runs'], naive[key]['runs']))
            wins = sum((ours > base) if better == 'high' else (ours < base)
                       for ours, base in pairs)
            parts.append(f'{what} {wins}/{len(pairs)}')
        lines.append(f'{label} better than naive, run by run: ' + ', '.join(parts))
    return lines


def _kill_storm_lines(storm: dict) -> list[str]:
    """Per DDS configuration: the plant's and the controller's worst publish() and the plant's
    state gaps at the subscriber kills (bench.kill_storm)."""
    lines = [f'kill storm ({storm["kills"]} subscriber kills, one per '
             f'{storm["kill_period_s"]:g} s: {", ".join(storm["victims"])}), '
             'publish() wall time [ms]:']
    for config, entry in storm['configs'].items():
        parts = []
        for node in ('plant', 'controller'):
            figures = entry.get(node, {}).get('publish')
            if figures is None:
                parts.append(f'{node} -')
                continue
            parts.append(f'{node} max {_number(figures["max_ms"], "ms")} p99.9 '
                         f'{_number(figures["p999_ms"], "ms")} (>5 ms: {figures["over_5ms"]}, '
                         f'>2 ms: {figures["over_2ms"]})')
        gap = entry.get('plant', {}).get('state_gap')
        if gap is not None:
            parts.append(f'state gap at a kill max {_number(gap["max_ms"], "ms")} median '
                         f'{_number(gap["median_ms"], "ms")} (>5 ms: {gap["kills_over_5ms"]}/'
                         f'{entry["kills_done"]} kills)')
        lines.append(f'  {config:14s} ' + '; '.join(parts))
    return lines


def format_report(result: dict) -> str:
    settings, machine = result['settings'], result['machine']
    lines = [f'make bench: {settings["repeats"]} x {settings["duration_s"]:g} s graph runs, '
             f'baselines {settings["baseline_duration_s"]:g} s, warm-up '
             f'{settings["warmup_s"]:g} s left out, SCHED_FIFO priority '
             f'{settings["realtime_priority"] or "off"}'
             + (f', loop pinned to CPUs {settings["loop_cpus"]}'
                if settings.get('loop_cpus', 'unpinned') != 'unpinned' else '')
             + f'; {machine["cpus"]} CPUs, load '
             f'{machine["load_before"][0]:.2f} before'
             + (f', {machine["load_during"]["median"]:.2f} median during'
                if 'load_during' in machine else ''), '']
    if 'loops' in result:
        lines += _loops_table(result) + ['']
    if 'cores' in result:
        header = (f'{"core step cost, closed loop at 1 kHz [us]":58s} {"plant p50/p99":>15s} '
                  f'{"ctrl p50/p99":>15s} {"cycle p50/p99":>15s}')
        lines += [header, '-' * len(header)]
        for name, costs in result['cores'].items():
            cells = [f'{costs[part]["p50_us"]:.1f}/{costs[part]["p99_us"]:.1f}'
                     for part in ('plant', 'controller', 'cycle')]
            lines.append(f'{name:58s} ' + ' '.join(f'{c:>15s}' for c in cells))
        lines.append('')
    if 'disturbance' in result:
        lines += _disturbance_lines(result['disturbance']) + ['']
    if 'scenarios' in result:
        header = (f'{"lockstep scenario":34s} {"layout":>9s} {"runs":>4s} {"sim [s]":>8s} '
                  f'{"loop [s]":>9s} {"RTF":>6s} {"whole [s]":>9s} {"exit":>4s}')
        lines += [header, '-' * len(header)]
        for name, figures in result['scenarios'].items():
            for layout, entry in (('separate', figures),
                                  ('composed', result.get('scenarios_composed', {}).get(name))):
                if entry is None:
                    continue
                lines.append(
                    f'{name:34s} {layout:>9s} {entry["plant_runs"]:4d} '
                    f'{entry["simulated_s"]:8.2f} {entry["loop_wall_s"]:9.2f} '
                    f'{entry["real_time_factor"]:6.2f} {entry["scenario_wall_s"]:9.1f} '
                    f'{entry["exit_code"]:4d}')
        lines.append('')
    if 'identification' in result:
        ident = result['identification']
        lines.append(f'identification (identify_minimal_model) of {ident["data_s"]:g} s of 1 kHz '
                     f'data ({ident["inputs"]} inputs, {ident["encoder_samples"]} encoder '
                     f'samples): {ident["seconds_median"]:.2f} s (median of '
                     f'{len(ident["seconds"])})')
    if 'volume' in result:
        volume = result['volume']
        lines.append(f'volume tests at full volume (bench.volume): '
                     f'{"PASS" if volume["passed"] else "FAIL"}, {volume["tests"]} tests in '
                     f'{volume["seconds"]:.0f} s')
    if 'watchdog' in result:
        dog = result['watchdog']
        if dog['kill_to_zero_ms']:
            lines.append(
                f'watchdog (realtime, command_timeout_s {dog["command_timeout_s"]:g}): controller '
                f'killed -> plant at 0 A: max {max(dog["kill_to_zero_ms"]):.1f} ms, median '
                f'{sorted(dog["kill_to_zero_ms"])[len(dog["kill_to_zero_ms"]) // 2]:.1f} ms; '
                f'last command -> 0 A: max {max(dog["silent_to_zero_ms"]):.1f} ms '
                f'({dog["measured"]}/{dog["trials"]} kills measured)')
        else:
            lines.append(f'watchdog: no kill measured ({dog["trials"]} trials)')
    if 'kill_storm' in result:
        lines += ([''] if lines[-1] else []) + _kill_storm_lines(result['kill_storm'])
    lines.append(f'bench wall time {result.get("bench_wall_s", 0.0) / 60:.1f} min')
    return '\n'.join(line.rstrip() for line in lines)


def write_doc_block(page, kind: str, head: str, table: str):
    """Replace the ``<!-- KIND:latest -->`` block of the Markdown ``page`` by ``head`` and
    ``table`` as a code block: what a measuring command writes into the docs, never a hand.
    Returns ``page``."""
    from hydraulic_common.core.atomic_file import write_atomically
    from hydraulic_scenarios.reproduce import rewrite_blocks

    block = head + '\n\n' + '\n'.join('    ' + line if line else '' for line in table.split('\n'))
    write_atomically(page, rewrite_blocks(page.read_text(), {'latest': block}, kind=kind))
    return page
