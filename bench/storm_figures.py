"""The kill storm's figures (``python -m bench.kill_storm``), ROS-free: publish() wall times,
the plant's state gaps at the kills, the machine's own stalls (the sleep loop beside the storm),
the slowest calls, and the table of every configuration side by side. The storm itself - the
processes, the kills - is :mod:`bench.kill_storm`.
"""

from __future__ import annotations

import math

import numpy as np
from hydraulic_common.core.topics import ACTUATOR_STATE, VALVE_COMMAND, recorded

__all__ = ['publish_figures', 'kill_gaps', 'gap_figures', 'machine_stalls', 'outside_stalls',
           'worst_publishes', 'storm_figures', 'format_table', 'SLOW_MS', 'GAP_MS',
           'FLOOR_STALL_MS', 'WORST', 'VICTIMS', 'STATE_TOPIC']

#: the subscribers killed in turn (their names in the table)
VICTIMS = ('bag_recorder', 'storm_controller', 'echo')
STATE_TOPIC = recorded(ACTUATOR_STATE)

SLOW_MS = (5.0, 2.0)      # publish() wall-time thresholds counted
GAP_MS = 5.0              # a kill whose state gap exceeds this is counted
#: [ms] An interval of the bare sleep loop running beside the storm longer than this is a
#: machine stall (vCPU stopped, the kernel busy): a publish() overlapping one is not the
#: middleware's. The loop runs one priority above the measured nodes, so that their own
#: demand for the 2 cores does not show up as a stall of the machine.
FLOOR_STALL_MS = 2.0
WORST = 5


def publish_figures(wall_ns: np.ndarray) -> dict:
    """max, p99.9, median [ms] and counts over :data:`SLOW_MS` of publish() wall times [ns]."""
    wall_ms = np.asarray(wall_ns, dtype=np.float64) * 1e-6
    figures: dict = {'calls': int(wall_ms.size)}
    if wall_ms.size == 0:
        figures.update(max_ms=math.nan, p999_ms=math.nan, median_ms=math.nan)
    else:
        figures.update(max_ms=float(wall_ms.max()),
                       p999_ms=float(np.percentile(wall_ms, 99.9)),
                       median_ms=float(np.median(wall_ms)))
    for threshold in SLOW_MS:
        figures[f'over_{threshold:g}ms'] = int(np.count_nonzero(wall_ms > threshold))
    return figures


def kill_gaps(publish_ns: np.ndarray, kills_ns: np.ndarray, period_ns: int) -> np.ndarray:
    """Per kill, the longest interval [ms] between two successive publications (``publish_ns``,
    monotonic) that overlaps [kill, kill + period] - so a stall that spans the kill or the
    window's end counts whole. NaN for a kill without a publication on both sides."""
    times = np.sort(np.asarray(publish_ns, dtype=np.int64))
    gaps = np.full(len(kills_ns), math.nan)
    if times.size < 2:
        return gaps
    intervals = np.diff(times)            # interval i: times[i] -> times[i + 1]
    for index, kill in enumerate(np.asarray(kills_ns, dtype=np.int64)):
        end = kill + period_ns
        # intervals with times[i + 1] > kill and times[i] < end
        first = int(np.searchsorted(times, kill, side='right')) - 1
        last = int(np.searchsorted(times, end, side='left')) - 1
        first, last = max(first, 0), min(last, intervals.size - 1)
        if first > last or times[first] >= end or times[first + 1] <= kill:
            continue
        gaps[index] = float(intervals[first:last + 1].max()) * 1e-6
    return gaps


def gap_figures(gaps_ms: np.ndarray, threshold_ms: float = GAP_MS) -> dict:
    """max and median of the per-kill gaps [ms], kills measured, kills over ``threshold_ms``."""
    gaps = np.asarray(gaps_ms, dtype=np.float64)
    measured = gaps[np.isfinite(gaps)]
    return {'kills_measured': int(measured.size),
            'max_ms': float(measured.max()) if measured.size else math.nan,
            'median_ms': float(np.median(measured)) if measured.size else math.nan,
            f'kills_over_{threshold_ms:g}ms': int(np.count_nonzero(measured > threshold_ms))}


def machine_stalls(floor_publish_s: np.ndarray, threshold_ms: float = FLOOR_STALL_MS
                   ) -> np.ndarray:
    """[start, end] [ns] of every interval of the sleep loop longer than ``threshold_ms``."""
    t = np.asarray(floor_publish_s, dtype=np.float64)
    if t.size < 2:
        return np.zeros((0, 2), np.int64)
    late = np.flatnonzero(np.diff(t) > threshold_ms * 1e-3)
    return np.stack([t[late] * 1e9, t[late + 1] * 1e9], axis=1).astype(np.int64)


def outside_stalls(start_ns: np.ndarray, wall_ns: np.ndarray, stalls_ns: np.ndarray
                   ) -> np.ndarray:
    """Which calls [start, start + wall] overlap none of ``stalls_ns`` (boolean mask)."""
    start = np.asarray(start_ns, dtype=np.int64)
    end = start + np.asarray(wall_ns, dtype=np.int64)
    if not len(stalls_ns):
        return np.ones(start.size, dtype=bool)
    stalls = stalls_ns[np.argsort(stalls_ns[:, 0])]
    # the last stall starting before the call ends: does it end after the call starts?
    index = np.searchsorted(stalls[:, 0], end, side='right') - 1
    overlap = (index >= 0) & (stalls[np.maximum(index, 0), 1] >= start)
    return ~overlap


def worst_publishes(start_ns: np.ndarray, wall_ns: np.ndarray, topic_index: np.ndarray,
                    topics: list[str], kills_ns: np.ndarray, count: int = WORST) -> list[dict]:
    """The ``count`` slowest publish() calls, slowest first: wall [ms], topic, seconds after
    the latest kill at or before its start (None: before the first kill)."""
    wall = np.asarray(wall_ns, dtype=np.int64)
    order = np.argsort(wall, kind='stable')[::-1][:count]
    kills = np.sort(np.asarray(kills_ns, dtype=np.int64))
    worst = []
    for i in order:
        start = int(start_ns[i])
        before = int(np.searchsorted(kills, start, side='right')) - 1
        worst.append({'wall_ms': float(wall[i]) * 1e-6, 'topic': topics[int(topic_index[i])],
                      'after_kill_s': None if before < 0 else (start - int(kills[before])) * 1e-9})
    return worst


def storm_figures(log: dict[str, np.ndarray], kills_ns: np.ndarray, period_ns: int,
                  state_topic: str | None = None,
                  stalls_ns: np.ndarray | None = None) -> dict:
    """Figures of one measured node from its publish log (``topics``, ``topic_index``,
    ``start_ns``, ``wall_ns``) over the storm [first kill, last kill + period]; with
    ``state_topic``, the per-kill gaps of that topic's publications too."""
    topics = [str(t) for t in log['topics']]
    start, wall, index = (np.asarray(log[k], dtype=np.int64)
                          for k in ('start_ns', 'wall_ns', 'topic_index'))
    kills = np.sort(np.asarray(kills_ns, dtype=np.int64))
    if kills.size:
        inside = (start >= kills[0]) & (start <= kills[-1] + period_ns)
    else:
        inside = np.zeros(start.size, dtype=bool)
    figures = {'publish': publish_figures(wall[inside]),
               'per_topic_calls': {topic: int(np.count_nonzero(inside & (index == i)))
                                   for i, topic in enumerate(topics)},
               'per_topic': {topic: publish_figures(wall[inside & (index == i)])
                             for i, topic in enumerate(topics)
                             if np.any(inside & (index == i))},
               'worst': worst_publishes(start[inside], wall[inside], index[inside], topics,
                                        kills)}
    if stalls_ns is not None:
        # The calls over 5 ms that no machine stall explains: what the middleware may own.
        clear = inside & outside_stalls(start, wall, stalls_ns)
        figures['publish_outside_stalls'] = publish_figures(wall[clear])
    if state_topic is not None:
        state = start[index == topics.index(state_topic)] if state_topic in topics \
            else np.zeros(0, np.int64)
        gaps = kill_gaps(state, kills, period_ns)
        figures['state_gap'] = gap_figures(gaps)
        figures['state_gap']['per_kill_ms'] = [None if math.isnan(g) else g for g in gaps]
    return figures


def _cell(value) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return '-'
    if isinstance(value, (int, str)):
        return str(value)
    return f'{value:.3f}' if abs(value) < 10 else f'{value:.1f}'


def format_table(result: dict) -> str:
    """The configurations as columns: publish() figures of plant and controller, the plant's
    state gaps at kills, then the five slowest publish() calls of each."""
    configs = list(result['configs'])
    width = max(16, *(len(c) + 2 for c in configs))
    header = f'{"kill storm (" + str(result["kills"]) + " kills)":44s}' + ''.join(
        f'{c:>{width}s}' for c in configs)
    lines = [header, '-' * len(header)]

    def row(label: str, get) -> None:
        cells = []
        for config in configs:
            try:
                cells.append(_cell(get(result['configs'][config])))
            except (KeyError, TypeError, AttributeError, ValueError, IndexError):
                cells.append('-')
        lines.append(f'{label:44s}' + ''.join(f'{c:>{width}s}' for c in cells))

    row('at each instant, the victim is', lambda r: {'kill': 'killed', 'stop': 'stopped',
                                                       'none': 'left running'}[r['action']])
    row('kills done (instants)', lambda r: r['kills_done'])
    row('plant / controller killed at the end (did not stop in 30 s)',
        lambda r: f'{"yes" if r["plant"]["killed_at_the_end"] else "no"} / '
                  f'{"yes" if r["controller"]["killed_at_the_end"] else "no"}')
    row('load average during the storm, median', lambda r: r['load']['median'])
    row('load average during the storm, max', lambda r: r['load']['max'])
    row('plant overruns', lambda r: int(r['plant_summary'].split(' overruns')[0].split()[-1]))
    row('plant samples skipped',
        lambda r: int(r['plant_summary'].split(' samples skipped')[0].split()[-1]))
    for node in ('plant', 'controller'):
        row(f'{node} publish() calls', lambda r, n=node: r[n]['publish']['calls'])
        row(f'{node} publish() max [ms]', lambda r, n=node: r[n]['publish']['max_ms'])
        row(f'{node} publish() p99.9 [ms]', lambda r, n=node: r[n]['publish']['p999_ms'])
        row(f'{node} publish() median [ms]', lambda r, n=node: r[n]['publish']['median_ms'])
        for threshold in SLOW_MS:
            key = f'over_{threshold:g}ms'
            row(f'{node} publish() > {threshold:g} ms',
                lambda r, n=node, k=key: r[n]['publish'][k])
    for node, topic in (('plant', STATE_TOPIC), ('controller', recorded(VALVE_COMMAND))):
        row(f'{node} {topic} publish() max [ms]',
            lambda r, n=node, t=topic: r[n]['per_topic'][t]['max_ms'])
        row(f'{node} {topic} publish() > 5 ms',
            lambda r, n=node, t=topic: r[n]['per_topic'][t]['over_5ms'])
    row(f'machine stalls (sleep loop interval > {FLOOR_STALL_MS:g} ms)',
        lambda r: r['machine_stalls'])
    for node in ('plant', 'controller'):
        row(f'{node} publish() > 5 ms outside machine stalls',
            lambda r, n=node: r[n]['publish_outside_stalls']['over_5ms'])
        row(f'{node} publish() max outside machine stalls [ms]',
            lambda r, n=node: r[n]['publish_outside_stalls']['max_ms'])
    row('plant state gap at a kill, max [ms]', lambda r: r['plant']['state_gap']['max_ms'])
    for victim in VICTIMS:
        row(f'  ... at a kill of {victim}, max [ms]',
            lambda r, v=victim: max((g for g, k in zip(r['plant']['state_gap']['per_kill_ms'],
                                                        r['kill_victims'])
                                     if k == v and g is not None), default=math.nan))
    row('plant state gap at a kill, median [ms]', lambda r: r['plant']['state_gap']['median_ms'])
    row(f'kills with a state gap > {GAP_MS:g} ms',
        lambda r: r['plant']['state_gap'][f'kills_over_{GAP_MS:g}ms'])
    for config in configs:
        entry = result['configs'][config]
        for node in ('plant', 'controller'):
            worst = entry.get(node, {}).get('worst', [])
            lines.append(f'{config} {node}: slowest publish() [ms] '
                         + (', '.join(f'{w["wall_ms"]:.2f} {w["topic"]} ('
                                      + ('before the first kill' if w['after_kill_s'] is None
                                         else f'+{w["after_kill_s"]:.3f} s')
                                      + ')' for w in worst) or '-'))
    return '\n'.join(lines)
