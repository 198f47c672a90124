"""The page of one FD sweep (``fd_sweep --doc PATH``): its four FDs against the published
ones, its safety counts and every flow, drawn from the sweep's own tables."""

from __future__ import annotations

import argparse
import os

from ..params import load_scenario
from ..reference import published_fd
from . import pages

SAFETY_TEXT = {'none': 'no safety: the strategy alone (as the authors ran it)',
               'layer': 'our first safety layer ([model.md](model.md), "The safety layer")',
               'filter': 'the 2-D safety filter, crash-free by construction '
                         '([safety.md](safety.md))'}


# Below this published flow (veh/h) a difference in % says nothing (17 against 120 veh/h
# at a jam is +606 %): the flow table leaves it out.
SMALL_FLOW = 1000.0


def _mean(values: list[float]) -> float:
    return sum(values) / len(values)


def _num(value, fmt: str = '.0f', unit: str = '') -> str:
    """A table cell: the value, or '·' where there is none."""
    return '·' if value in ('', None) else f'{float(value):{fmt}}{unit}'


def _span(low: float, high: float) -> str:
    return f'{low:.0f}' if low == high else f'{low:.0f}-{high:.0f}'


def capacities(summary: list[dict]) -> str:
    """Per scenario: capacity, critical and maximum density, ours beside the published."""
    lines = ['| scenario | capacity (veh/h) | published | difference | critical density '
             '(veh/km) | published | max density (veh/km) | published | plateau within 95 % '
             'of capacity (veh/km) |', '|---|---:|---:|---:|---:|---:|---:|---:|---|']
    for s in summary:
        jam = _num(s['max_density_veh_km'])
        lines.append(' | '.join([
            f'| {s["scenario"]}', _num(s['capacity_veh_h']),
            _num(s.get('published_capacity_veh_h')),
            _num(s.get('capacity_diff_pct'), '+.1f', ' %'),
            _num(s['critical_density_veh_km']),
            _num(s.get('published_critical_density_veh_km')),
            jam if s['max_density_observed'] else f'> {jam} (not reached)',
            _num(s.get('published_max_density_veh_km')),
            _span(s['plateau_min_veh_km'], s['plateau_max_veh_km']) + ' |']))
    return '\n'.join(lines)


def safety(rows: list[dict], scenarios: list[str], filtered: bool) -> str:
    """Per scenario: runs, overlap and road-exit onsets (and in how many runs), unsafe pairs
    and, with the filter, the share of commands it changed (mean over runs, largest)."""
    head = '| scenario | runs | overlap onsets (runs with any) | road-exit onsets (runs with any)'
    head += ' | unsafe pairs | commands changed by the filter: mean, largest |' if filtered \
        else ' |'
    lines = [head, '|---|---:|---:|---:|' + ('---:|---|' if filtered else '')]
    for s in scenarios + ['all']:
        mine = [r for r in rows if s == 'all' or r['scenario'] == s]
        if not mine:
            continue
        cells = [f'| {s}', str(len(mine)),
                 f'{sum(r["crashes"] for r in mine)} ({sum(r["crashes"] > 0 for r in mine)})',
                 f'{sum(r["road_exits"] for r in mine)} '
                 f'({sum(r["road_exits"] > 0 for r in mine)})']
        if filtered:
            unsafe = [r['unsafe_pairs'] for r in mine if r['unsafe_pairs'] != '']
            share = [r['filter_changed_share'] for r in mine if r['filter_changed_share'] != '']
            cells += [str(sum(unsafe)) if unsafe else '·',
                      f'{100 * _mean(share):.1f} %, {100 * max(share):.1f} %' if share else '·']
        lines.append(' | '.join(cells) + ' |')
    return '\n'.join(lines)


def flows(rows: list[dict], scenarios: list[str]) -> str:
    """Per density and scenario: the mean flow over seeds (min-max), and beside it the
    published flow at that density and the difference where the published flow is > 0."""
    published = published_fd()
    dens = sorted({r['density_veh_km'] for r in rows})
    lines = ['| density (veh/km) | ' + ' | '.join(scenarios) + ' |',
             '|---:|' + '---|' * len(scenarios)]
    for d in dens:
        cells = [f'| {d:.0f}']
        for s in scenarios:
            at = [r['flow_veh_h'] for r in rows if r['scenario'] == s
                  and abs(r['density_veh_km'] - d) < 1e-9]
            if not at:
                cells.append('')
                continue
            mean = _mean(at)
            cell = f'**{mean:.0f}** ({min(at):.0f}-{max(at):.0f})' if len(at) > 1 \
                else f'**{mean:.0f}**'
            ref = next((f for pd, f in published.get(s, []) if abs(pd - d) < 1e-9), None)
            if ref is not None:
                cell += f'; published {ref:.0f}' + (f', {100 * (mean / ref - 1):+.0f} %'
                                                    if ref > SMALL_FLOW else '')
            cells.append(cell)
        lines.append(' | '.join(cells) + ' |')
    return '\n'.join(lines)


def intro(args: argparse.Namespace, rows: list[dict]) -> str:
    """What the sweep ran and where its results are."""
    seeds = ', '.join(map(str, sorted({r['seed'] for r in rows})))
    steps = sorted({r['steps'] for r in rows})
    window = args.window or load_scenario(args.scenarios[0], args.family).measurement.window
    extended = (f', extended by {args.grid_step} until the flow is back to ~0 or the vehicles '
                'no longer fit' if args.extend else '')
    extended += (f', one point {args.grid_step // 2} below the first jammed n'
                 if args.refine else '')
    published = any(s in published_fd() for s in args.scenarios)
    return (f'Family `{args.family}` ([model.md](model.md): the families, their presets and '
            f'their differences), {SAFETY_TEXT[args.safety]}, engine {args.engine}; on the '
            f'1 km ring n vehicles are n veh/km: n = {", ".join(map(str, args.grid))}'
            f'{extended}; K = {", ".join(map(str, steps))} steps of 0.2 s, the flow of the '
            f'detector at x = L/2 over the last {window} steps; '
            f'seeds {seeds}; {len(rows)} runs.'
            + (' The published FD is the authors\' recorded Fig. 3 '
               '(`tf_core/reference/authors2019_recorded_fd.csv`): hollow markers on dotted '
               'lines in the figure.' if published else '')
            + f' The rows are `{os.path.join(args.out, "fd.csv")}` (one per run), the summary '
            f'`fd_summary.csv` and the comparison per published density '
            f'`fd_vs_published.csv` beside it. Bars: the seeds\' min..max; a circled point had '
            'a crash or a road exit.')


def write(args: argparse.Namespace, command: str, rows: list[dict], summary: list[dict],
          png: str) -> None:
    """The sweep's page at ``args.doc``, its figure beside it (named after the page)."""
    name = os.path.splitext(os.path.basename(args.doc))[0] + '.png'
    body = '\n'.join([
        '## Against the published FD', '', capacities(summary), '',
        '## Safety, counted exactly on every step of every run', '',
        safety(rows, args.scenarios, args.safety == 'filter'), '',
        '## Flow per density', '',
        'Flow (veh/h): the mean over seeds (min-max); where the published FD has a point, '
        f'its flow and, where that is above {SMALL_FLOW:.0f} veh/h, our difference from it.',
        '', flows(rows, args.scenarios)])
    pages.write_page(args.doc, f'The fundamental diagrams of `{args.family}`, safety '
                     f'`{args.safety}`', command, intro(args, rows), [(png, name)], body,
                     [args.out])
