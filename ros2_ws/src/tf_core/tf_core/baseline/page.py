"""The baseline's page (``python -m tf_core.baseline --doc PATH``): SUMO's capacities, the
published and our own against them (claim 2), how lane-free the sublane model is, and
every flow, drawn from the sweep's own tables."""

from __future__ import annotations

import argparse
import os

from ..studies import pages
from ..studies.experiment import JAM_FRACTION, summarise
from .models import model_by_name


def _span(low: float, high: float) -> str:
    return f'{low:.0f}' if low == high else f'{low:.0f}-{high:.0f}'


def capacities(summary: list[dict], rows: list[dict]) -> str:
    """Per baseline: capacity (per lane), critical density, plateau, the flow where the
    ring is fullest, collisions."""
    lines = ['| baseline | capacity (veh/h) | per lane (veh/h) | critical density (veh/km) | '
             'plateau within 95 % (veh/km) | fullest ring: density, flow | collisions | runs |',
             '|---|---:|---:|---:|---|---|---:|---:|']
    for s in summary:
        model = model_by_name(s['scenario'])
        mine = [r for r in rows if r['scenario'] == s['scenario']]
        last = max(r['density_veh_km'] for r in mine)
        at = [r['flow_veh_h'] for r in mine if r['density_veh_km'] == last]
        per_lane = (f'{s["capacity_veh_h"] / model.ring.lanes:.0f}' if not model.sublane
                    else '(one lane)')
        lines.append(f'| `{s["scenario"]}` | {s["capacity_veh_h"]:.0f} | {per_lane} | '
                     f'{s["critical_density_veh_km"]:.0f} | '
                     f'{_span(s["plateau_min_veh_km"], s["plateau_max_veh_km"])} | '
                     f'{last:.0f}: {sum(at) / len(at):.0f}'
                     f'{"" if s["max_density_observed"] else " (not back to ~0)"} | '
                     f'{s["crashes"]} | {len(mine)} |')
    return '\n'.join(lines)


def claim2(summary: list[dict], ours: list[dict]) -> str:
    """Per scenario: the published capacity and ours, and each one's ratio to every
    lane-based baseline's capacity."""
    lanes = [s for s in summary if not model_by_name(s['scenario']).sublane]
    family = ', '.join(dict.fromkeys(f'`{r["family"]}` safety `{r["safety"]}`' for r in ours))
    head = (f'| scenario | published capacity | ours ({family}) | '
            + ' | '.join(f'published / ours vs `{s["scenario"]}`' for s in lanes) + ' |')
    lines = [head, '|---|---:|---:|' + '---|' * len(lanes)]
    scenarios = list(dict.fromkeys(r['scenario'] for r in ours))
    for o in summarise(ours, scenarios, JAM_FRACTION):
        pub = o.get('published_capacity_veh_h')
        ratios = [f'{pub / s["capacity_veh_h"]:.2f} / ' if pub else '· / ' for s in lanes]
        ratios = [f'{r}{o["capacity_veh_h"] / s["capacity_veh_h"]:.2f}'
                  for r, s in zip(ratios, lanes)]
        lines.append(f'| {o["scenario"]} | {f"{pub:.0f}" if pub else "·"} | '
                     f'{o["capacity_veh_h"]:.0f} | ' + ' | '.join(ratios) + ' |')
    return '\n'.join(lines)


def lane_free(summary: list[dict], lateral: list[dict]) -> str:
    """The sublane runs' lateral spread at the capacity of their model."""
    crit = {s['scenario']: s['critical_density_veh_km'] for s in summary}
    at = [r for r in lateral if r['density_veh_km'] == crit.get(r['scenario'])]
    lines = ['| run | flow (veh/h) | streams | width occupied | near our zone centres '
             '(uniform: 50 %) | per-vehicle lateral range (m) |', '|---|---:|---:|---:|---:|---:|']
    lines += [f'| `{r["scenario"]}`, n = {r["n"]:.0f}, seed {r["seed"]:.0f} | '
              f'{r["flow_veh_h"]:.0f} | {r["streams"]:.0f} | '
              f'{100 * r["occupied_width_share"]:.0f} % | {100 * r["near_centre_share"]:.0f} % | '
              f'{r["mean_vehicle_range_m"]:.2f} |' for r in at]
    return '\n'.join(lines)


def flows(rows: list[dict], models: list[str]) -> str:
    """Per density and baseline: the mean flow over seeds (min-max)."""
    lines = ['| density (veh/km) | ' + ' | '.join(f'`{m}`' for m in models) + ' |',
             '|---:|' + '---|' * len(models)]
    for d in sorted({r['density_veh_km'] for r in rows}):
        cells = []
        for m in models:
            at = [r['flow_veh_h'] for r in rows if r['scenario'] == m
                  and r['density_veh_km'] == d]
            cells.append('' if not at else f'{sum(at) / len(at):.0f}'
                         + (f' ({min(at):.0f}-{max(at):.0f})' if len(at) > 1 else ''))
        lines.append(f'| {d:.0f} | ' + ' | '.join(cells) + ' |')
    return '\n'.join(lines)


def intro(args: argparse.Namespace, rows: list[dict]) -> str:
    """What the sweep ran."""
    engines = ', '.join(sorted({r['engine'] for r in rows}))
    seeds = ', '.join(map(str, sorted({r['seed'] for r in rows})))
    refined = (f', then every n within {args.refine_span} of each peak on a '
               f'{args.refine_step} veh/km grid' if args.refine else '')
    extended = (', extended while the flow is not back to ~0 and the vehicles fit'
                if args.extend else '')
    return (f'Lane-based traffic in SUMO ({engines}) on our 1 km ring with our vehicles, '
            f'K = {args.steps} steps of 0.2 s, the flow of our detector at x = L/2 over the '
            f'last {args.window}; the grid n = {", ".join(map(str, args.grid))}{refined}'
            f'{extended}; seeds {seeds}; {len(rows)} runs. What is simulated, SUMO\'s '
            'options and the limits: [baseline.md](baseline.md). The figure: SUMO\'s FDs '
            'beside ours and the published ones; right, where the sublane model ran, its '
            'vehicles\' lateral positions at its capacity, our three zone centres marked.')


def write(args: argparse.Namespace, command: str, rows: list[dict], summary: list[dict],
          lateral: list[dict], ours: list[dict], png: str) -> None:
    """The baseline's page at ``args.doc``, its figure beside it."""
    models = [m for m in args.models if any(r['scenario'] == m for r in rows)]
    body = ['## Capacities', '', capacities(summary, rows), '']
    if ours:
        body += ['## Claim 2: the lane-free capacities against the lanes', '',
                 'The published capacity and ours (from `' + args.ours + '`), each divided by '
                 'the capacity of every lane-based baseline.', '', claim2(summary, ours), '']
    if lateral:
        body += ['## How lane-free the sublane model is', '',
                 'At its capacity, over the window: the number of streams of vehicles across '
                 'the road, the share of its width they occupy, the share of samples within '
                 "0.85 m of our three zone centres and how far a vehicle moves sideways "
                 '(`sublane_lateral.csv`; the measures: `tf_core/baseline/lateral.py`).', '',
                 lane_free(summary, lateral), '']
    body += ['## Flow per density', '', 'Flow (veh/h): the mean over seeds (min-max).', '',
             flows(rows, models)]
    sources = [args.out] + ([os.path.dirname(args.ours) or '.'] if ours else [])
    pages.write_page(args.doc, 'Claim 2 against SUMO: the lane-based FDs', command,
                     intro(args, rows), [(png, os.path.splitext(os.path.basename(args.doc))[0]
                                          + '.png')], '\n'.join(body), sources)
