"""Which differences between the authors' 2019 code and the text carry the published FDs.

Two families of variants, each run on a grid around the capacity of every scenario:

* single: ``authors2019-D_text``, the authors' family with one difference D taken back to
  the text (the capacity lost is what D carries);
* cumulative: ``paper``, ``paper+D1``, ``paper+D1+D2``, ... adding one difference at a time
  in the order of ``presets/scenarios.yaml`` until every one is in (``authors2019``).

A variant whose scenario equals one already run (e.g. the widened road's width for the
three other scenarios) is not run again: its rows are those of the equal one, relabelled.
Writes ``fd.csv`` (every run, its own family label), ``ablation.csv`` (capacity and
critical density per variant and scenario, the change against ``authors2019``, crashes
and road exits), ``ablation.md`` (the same as a Markdown table) and ``ablation.png`` (the
single variants as bars, the cumulative path as lines, the published capacities marked)
into ``--out``.
"""

from __future__ import annotations

import argparse
import os
import sys
import time

from ..params import SAFETY_MODES, difference_names, load_scenario, scenario_names
from ..reference import published_fd
from . import pages, scheduler
from .experiment import Point, peak_and_jam, run_point
from .fd_table import FD_COLUMNS, read_rows, write_csv

REFERENCE = 'authors2019'
ABLATION_COLUMNS = ('variant', 'kind', 'difference', 'scenario', 'capacity_veh_h',
                    'critical_density_veh_km', 'change_vs_authors2019_pct',
                    'published_capacity_veh_h', 'crashes', 'road_exits', 'runs')
# Densities (veh/km on the 1 km ring) at the capacities of the text's and the code's FDs
# (200-250; the widened road: 200 ours, 300 published): two per scenario, so that the 27
# variants fit in an hour on two cores. A variant's capacity is the larger of its two flows.
GRID = {'nominal_widened': (200, 300)}
DEFAULT_GRID = (200, 250)


def variants() -> list[tuple[str, str, str]]:
    """(family label, kind, difference) of every variant, the reference first."""
    diffs = difference_names()
    out = [(REFERENCE, 'reference', '')]
    out += [(f'{REFERENCE}-{d}_text', 'single', d) for d in diffs]
    out += [('paper' + ''.join(f'+{d}' for d in diffs[:k]), 'cumulative',
             diffs[k - 1] if k else '') for k in range(len(diffs))]
    return out


def plan(families: list[str], seeds: list[int],
         safety: str) -> tuple[list[Point], dict[Point, Point]]:
    """The points to run, and for each point whose scenario repeats one already planned,
    the planned point whose row it takes."""
    points, same, seen = [], {}, {}
    for family in families:
        for s in scenario_names(family):
            scenario = load_scenario(s, family, strategy={'safety': safety})
            meas = scenario.measurement
            for n in GRID.get(s, DEFAULT_GRID):
                for seed in seeds:
                    p = Point(s, family, safety, n, seed, meas.steps, meas.window)
                    key = (scenario.replace(name=s), n, seed)
                    if key in seen:
                        same[p] = seen[key]
                    else:
                        seen[key] = p
                        points.append(p)
    return points, same


def run_all(points: list[Point], backend: scheduler.Backend, out: str) -> dict[Point, dict]:
    """Every point's row, on the backend (its journal: ``out/runs/``), with one progress
    line per run."""
    rows = {}

    def finished(p: Point, row: dict) -> str:
        rows[p] = row
        return (f'{p.family:<40.40} {p.scenario:<17} n={p.n:3d} seed={p.seed} '
                f'flow={row["flow_veh_h"]:7.0f} crashes={row["crashes"]} '
                f'exits={row["road_exits"]}')

    journal = scheduler.Journal(os.path.join(out, 'runs'))
    with scheduler.Runner(backend, 'fd_ablation') as runner:
        for p in points:
            runner.submit(run_point, p, finished, journal)
        runner.run()
    return rows


def table(rows: list[dict]) -> list[dict]:
    """One row per variant and scenario: capacity over the grid (mean of seeds)."""
    published = {s: peak_and_jam(dict(pts), 0.0)[1] for s, pts in published_fd().items()}
    out = []
    for family, kind, diff in variants():
        for s in scenario_names(family):
            mine = [r for r in rows if r['family'] == family and r['scenario'] == s]
            flows = {}
            for r in mine:
                flows.setdefault(r['density_veh_km'], []).append(r['flow_veh_h'])
            mean = {d: sum(f) / len(f) for d, f in flows.items()}
            crit = max(mean, key=mean.get)
            out.append({'variant': family, 'kind': kind, 'difference': diff, 'scenario': s,
                        'capacity_veh_h': round(mean[crit], 1),
                        'critical_density_veh_km': crit,
                        'published_capacity_veh_h': published.get(s, ''),
                        'crashes': sum(r['crashes'] for r in mine),
                        'road_exits': sum(r['road_exits'] for r in mine), 'runs': len(mine)})
    ref = {r['scenario']: r['capacity_veh_h'] for r in out if r['variant'] == REFERENCE}
    for r in out:
        r['change_vs_authors2019_pct'] = round(100.0 * (r['capacity_veh_h'] / ref[r['scenario']]
                                                        - 1.0), 1)
    return out


def markdown(summary: list[dict]) -> str:
    """The ablation as a Markdown table: capacity (change vs authors2019) per scenario; a
    step of the path from the text is named by the difference it adds."""
    scenarios = list(dict.fromkeys(r['scenario'] for r in summary))
    head = ('| variant | ' + ' | '.join(scenarios) + ' | crashes | road exits |\n'
            + '|---' * (len(scenarios) + 3) + '|\n')
    lines = []
    for family in dict.fromkeys(r['variant'] for r in summary):
        mine = {r['scenario']: r for r in summary if r['variant'] == family}
        first = next(iter(mine.values()))
        label = (f'+{first["difference"]}' if first['kind'] == 'cumulative'
                 and first['difference'] else family)
        cells = [f'{mine[s]["capacity_veh_h"]:.0f} ({mine[s]["change_vs_authors2019_pct"]:+.1f} %)'
                 for s in scenarios]
        lines.append(f'| `{label}` | ' + ' | '.join(cells)
                     + f' | {sum(r["crashes"] for r in mine.values())}'
                     + f' | {sum(r["road_exits"] for r in mine.values())} |')
    return head + '\n'.join(lines) + '\n'


def plot(summary: list[dict], path: str) -> None:
    """Left: capacity change of each single variant against authors2019, per scenario.
    Right: capacity along the cumulative path, with the published capacities."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    from .fd_plot import STYLE
    scenarios = list(dict.fromkeys(r['scenario'] for r in summary))
    single = [r for r in summary if r['kind'] == 'single']
    steps = [r for r in summary if r['kind'] in ('cumulative', 'reference')]
    diffs = list(dict.fromkeys(r['difference'] for r in single))
    fig, (left, right) = plt.subplots(1, 2, figsize=(13.0, 5.5), dpi=110)
    height = 0.8 / len(scenarios)
    for k, s in enumerate(scenarios):
        colour, marker, label = STYLE.get(s, ('k', 'x', s))
        change = [next(r['change_vs_authors2019_pct'] for r in single
                       if r['scenario'] == s and r['difference'] == d) for d in diffs]
        left.barh([i + k * height for i in range(len(diffs))], change, height=height,
                  color=colour, label=label)
        # the path ends with every difference in: authors2019 itself (a stable sort)
        route = sorted((r for r in steps if r['scenario'] == s),
                       key=lambda r: r['kind'] == 'reference')
        right.plot(range(len(route)), [r['capacity_veh_h'] for r in route], color=colour,
                   marker=marker, label=label)
        pub = route[0]['published_capacity_veh_h']
        if pub != '':
            right.axhline(pub, color=colour, ls=':', lw=1.0)
    left.set_yticks([i + 0.4 - 0.5 * height for i in range(len(diffs))], diffs, fontsize=8)
    left.invert_yaxis()
    left.axvline(0.0, color='k', lw=0.8)
    left.set_xlabel('capacity change with the difference taken back to the text (%)')
    left.set_title('authors2019-D_text vs authors2019', fontsize=10)
    left.legend(fontsize=8)
    labels = ['paper'] + [f'+{d}' for d in diffs]
    right.set_xticks(range(len(labels)), labels, rotation=60, ha='right', fontsize=8)
    right.set_ylabel('capacity (veh/h)')
    right.set_title('from the text to the code, one difference at a time '
                    '(dotted: published)', fontsize=10)
    right.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    ap = argparse.ArgumentParser(
        prog='fd_ablation',
        description='The capacities of the four scenarios with each difference between the '
                    "authors' 2019 code and the text switched back (from authors2019), and "
                    'on the path from the text (paper) to authors2019 adding one at a time.')
    ap.add_argument('--seeds', nargs='+', type=int, default=[1],
                    help='seeds per point [%(default)s]')
    ap.add_argument('--safety', choices=SAFETY_MODES, default='none',
                    help='none: as the authors ran it; layer, filter: with our safety layer '
                         'or filter [%(default)s]')
    ap.add_argument('--jobs', type=int, default=os.cpu_count() or 1,
                    help='parallel worker processes [%(default)s]')
    scheduler.add_options(ap)
    ap.add_argument('--out', default='results/ablation', help='output folder [%(default)s]')
    ap.add_argument('--table-only', action='store_true',
                    help='run nothing: write the tables and the plot from the fd.csv in --out')
    ap.add_argument('--doc', default=None, metavar='PATH',
                    help='also write the study\'s page there (the tables, the plot copied '
                         'beside it, the command, machine and date that made them)')
    args = ap.parse_args(argv)
    if args.jobs < 1:
        ap.error(f'--jobs={args.jobs} is invalid: accepted range is an integer >= 1')
    args.backend = scheduler.backend_of(args, ap)
    if any(s < 0 for s in args.seeds):
        ap.error('--seeds must be integers >= 0')
    return args


def page_body(summary: list[dict]) -> str:
    """The page's tables: each difference taken back, then the path from the text."""
    single = [r for r in summary if r['kind'] in ('reference', 'single')]
    path = [r for r in summary if r['kind'] == 'cumulative']
    path += [r for r in summary if r['kind'] == 'reference']
    return '\n'.join([
        '## Each difference taken back to the text', '',
        'Capacity (veh/h) and its change against `authors2019`; overlap onsets and road-exit '
        'onsets over the variant\'s runs.', '', markdown(single),
        '## From the text to the code, one difference at a time', '',
        'From `paper` (the text as written) adding the differences in the order of '
        '`presets/scenarios.yaml`; the last step is `authors2019` itself.', '',
        markdown(path)])


def intro(args: argparse.Namespace, runs: int) -> str:
    """What the study ran."""
    grids = '; '.join(f'{s.replace("_", " ")} {" and ".join(map(str, g))}'
                      for s, g in GRID.items())
    return (f'Every variant of `authors2019` with safety `{args.safety}` (`none`: as the '
            f'authors ran it), seed(s) {", ".join(map(str, args.seeds))}, at two densities '
            f'per scenario ({" and ".join(map(str, DEFAULT_GRID))} veh/km; {grids}), its '
            'capacity the larger of the two flows; a variant whose scenario equals one '
            f'already run takes its rows: {runs} rows in all, one per variant, scenario, '
            'density and seed, with overlaps (onsets) and road exits counted exactly. The '
            'differences and their text values: [model.md](model.md), "The authors\' 2019 '
            'code". Left: the capacity change of '
            'each difference taken back; right: the path from the text to the code, the '
            'published capacities dotted.')


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    os.makedirs(args.out, exist_ok=True)
    command = pages.command_line('tf_core.studies.ablation', argv)
    fd_csv = os.path.join(args.out, 'fd.csv')
    start = time.perf_counter()
    if args.table_only:
        if not os.path.isfile(fd_csv):
            print(f'fd_ablation: error: no {fd_csv}; run without --table-only',
                  file=sys.stderr)
            return 1
        rows = read_rows(fd_csv)
    else:
        families = [f for f, _, _ in variants()]
        points, same = plan(families, args.seeds, args.safety)
        print(f'fd_ablation: {len(families)} variants, {len(points)} runs ({len(same)} '
              f'repeats taken from equal scenarios), seeds={args.seeds}, '
              f'safety={args.safety}, on {args.backend.describe()}', flush=True)
        done = run_all(points, args.backend, args.out)
        rows = [dict(done[p], family=p.family) for p in points]
        rows += [dict(done[q], family=p.family) for p, q in same.items()]
        write_csv(fd_csv, FD_COLUMNS, rows)
        pages.record(args.out, command, time.perf_counter() - start)
    summary = table(rows)
    write_csv(os.path.join(args.out, 'ablation.csv'), ABLATION_COLUMNS, summary)
    text = markdown(summary)
    with open(os.path.join(args.out, 'ablation.md'), 'w') as fh:
        fh.write(text)
    png = os.path.join(args.out, 'ablation.png')
    plot(summary, png)
    print('\n' + text)
    print(f'wrote {args.out}/fd.csv, ablation.csv, ablation.md, ablation.png '
          f'(wall {time.perf_counter() - start:.0f} s)')
    if args.doc:
        pages.write_page(args.doc, 'What carries the published figure: the ablation',
                         command, intro(args, len(rows)), [(png, 'ablation.png')],
                         page_body(summary), [args.out])
        print(f'wrote {args.doc}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
