"""What safety costs: the FDs of each strategy with no safety, the layer and the filter.

For every family (strategy) and every ``Strategy.safety`` mode it runs the FD sweep of
:mod:`tf_core.studies.experiment` into ``OUT/<family>__<safety>/`` (skipped when that folder
already holds a complete sweep of the same settings, unless ``--rerun``; the sweeps run
at once, on local processes or Dask: :mod:`tf_core.studies.scheduler`) and writes:

* ``safety.csv``: per family, scenario and mode the capacity, its ratio to the published
  capacity, the critical density, crashes, road exits, pairs found unsafe by the filter,
  and the share of vehicle-steps whose command the filter changed (over the whole FD and
  at the capacity point);
* ``safety.md``: the same as a Markdown table, one row per family and scenario;
* ``filter_changes.png``: the share of commands the filter changed against density, per
  family (one panel each) and scenario.
"""

from __future__ import annotations

import argparse
import os
import sys

from ..params import SAFETY_MODES, ParameterError, scenario_names
from . import experiment, pages, scheduler
from .fd_table import read_rows, write_csv

COLUMNS = ('family', 'scenario', 'safety', 'capacity_veh_h', 'published_capacity_veh_h',
           'capacity_vs_published_pct', 'critical_density_veh_km', 'crashes', 'road_exits',
           'unsafe_pairs', 'filter_changed_share', 'filter_changed_share_at_capacity',
           'runs', 'seeds')
DEFAULT_FAMILIES = ('paper', 'authors2019', 'authors2019+safe_following')


def folder(out: str, family: str, safety: str) -> str:
    """The sweep folder of one family and safety mode."""
    return os.path.join(out, f'{family}__{safety}')


def _settings(args: argparse.Namespace, family: str, safety: str) -> list[str]:
    argv = ['--family', family, '--safety', safety, '--seeds', *map(str, args.seeds),
            '--out', folder(args.out, family, safety)]
    return argv


def run_sweeps(args: argparse.Namespace) -> None:
    """Run every (family, mode) sweep not already complete with the same settings, all at
    once on the backend."""
    plans = [(f'{family} / {safety}', _settings(args, family, safety))
             for family in args.families for safety in args.safety]
    experiment.run_kept(plans, args.rerun, args.backend, 'safety_table')


def load(out: str, families: list[str], modes: list[str]) -> dict[tuple[str, str], list]:
    """The typed rows of every sweep there, by (family, mode)."""
    fds = {}
    for family in families:
        for safety in modes:
            path = os.path.join(folder(out, family, safety), 'fd.csv')
            if os.path.isfile(path):
                fds[(family, safety)] = read_rows(path)
    return fds


def summary(fds: dict[tuple[str, str], list]) -> list[dict]:
    """One row per family, scenario and mode from the sweeps' rows (:func:`load`)."""
    rows = []
    for (family, safety), fd in fds.items():
        scenarios = [s for s in scenario_names(family) if any(r['scenario'] == s for r in fd)]
        for s in experiment.summarise(fd, scenarios, experiment.JAM_FRACTION):
            mine = [r for r in fd if r['scenario'] == s['scenario']]
            at_cap = [r for r in mine if r['density_veh_km'] == s['critical_density_veh_km']]
            pub = s.get('published_capacity_veh_h')
            rows.append({
                'family': family, 'scenario': s['scenario'], 'safety': safety,
                'capacity_veh_h': s['capacity_veh_h'], 'published_capacity_veh_h': pub,
                'capacity_vs_published_pct': (round(100.0 * s['capacity_veh_h'] / pub, 1)
                                              if pub else ''),
                'critical_density_veh_km': s['critical_density_veh_km'],
                'crashes': s['crashes'], 'road_exits': s['road_exits'],
                'unsafe_pairs': sum(r['unsafe_pairs'] for r in mine),
                'filter_changed_share': round(_mean(r['filter_changed_share']
                                                    for r in mine), 4),
                'filter_changed_share_at_capacity': round(_mean(
                    r['filter_changed_share'] for r in at_cap), 4),
                'runs': len(mine), 'seeds': s['seeds']})
    return rows


def _mean(values) -> float:
    v = list(values)
    return sum(v) / len(v) if v else 0.0


def markdown(rows: list[dict], modes: list[str]) -> str:
    """A table: family and scenario, then per mode the capacity (% of the published one)
    and its safety counts; the filter's share of changed commands."""
    head = ['family', 'scenario', 'published']
    for m in modes:
        head += [f'{m}: capacity (% publ.)', f'{m}: crashes / exits']
    if 'filter' in modes:
        head += ['filter: commands changed (all / at capacity)']
    lines = ['| ' + ' | '.join(head) + ' |', '|' + '---|' * len(head)]
    keys = sorted({(r['family'], r['scenario']) for r in rows},
                  key=lambda k: ([r['family'] for r in rows].index(k[0]), k[1]))
    for family, scenario in keys:
        by = {r['safety']: r for r in rows
              if r['family'] == family and r['scenario'] == scenario}
        pub = next(iter(by.values()))['published_capacity_veh_h']
        cells = [family, scenario, f'{pub:.0f}' if pub else '']
        for m in modes:
            r = by.get(m)
            if r is None:
                cells += ['', '']
                continue
            pct = f' ({r["capacity_vs_published_pct"]:.0f} %)' if pub else ''
            cells += [f'{r["capacity_veh_h"]:.0f}{pct}', f'{r["crashes"]} / {r["road_exits"]}']
        if 'filter' in modes:
            r = by.get('filter')
            cells += [f'{100 * r["filter_changed_share"]:.1f} % / '
                      f'{100 * r["filter_changed_share_at_capacity"]:.1f} %' if r else '']
        lines.append('| ' + ' | '.join(cells) + ' |')
    return '\n'.join(lines) + '\n'


def plot_changes(fds: dict[tuple[str, str], list], path: str) -> None:
    """The filter's share of changed commands (%) against density, a panel per family."""
    from .fd_plot import STYLE, plt
    have = [(family, fd) for (family, safety), fd in fds.items() if safety == 'filter']
    if not have:
        return
    fig, axes = plt.subplots(1, len(have), figsize=(5.0 * len(have), 4.0), dpi=110,
                             squeeze=False, sharey=True)
    for ax, (family, fd) in zip(axes[0], have):
        for scenario in scenario_names(family):
            pts = sorted({r['density_veh_km'] for r in fd if r['scenario'] == scenario})
            if not pts:
                continue
            share = [100.0 * _mean(r['filter_changed_share'] for r in fd
                                   if r['scenario'] == scenario and r['density_veh_km'] == d)
                     for d in pts]
            colour, marker, label = STYLE.get(scenario, ('k', 'x', scenario))
            ax.plot(pts, share, color=colour, marker=marker, ms=4, label=label)
        ax.set_title(family)
        ax.set_xlabel('density (veh/km)')
        ax.grid(alpha=0.3)
    axes[0][0].set_ylabel('commands changed by the filter (% of vehicle-steps)')
    axes[0][0].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    ap = argparse.ArgumentParser(
        prog='python -m tf_core.studies.safety_table',
        description='The FDs of each strategy with safety none, layer and filter, and a '
                    'table of their capacities beside the published ones.')
    ap.add_argument('--families', nargs='+', default=list(DEFAULT_FAMILIES),
                    help='families (strategies) [%(default)s]')
    ap.add_argument('--safety', nargs='+', default=list(SAFETY_MODES), choices=SAFETY_MODES,
                    help='safety modes [%(default)s]')
    ap.add_argument('--seeds', nargs='+', type=int, default=[1],
                    help='seeds per point [%(default)s]')
    ap.add_argument('--jobs', type=int, default=os.cpu_count() or 1,
                    help='parallel worker processes [%(default)s]')
    scheduler.add_options(ap)
    ap.add_argument('--out', default='results/safety', help='output folder [%(default)s]')
    ap.add_argument('--rerun', action='store_true',
                    help='run sweeps again even where complete ones are there (every run: '
                         'implies --no-resume)')
    ap.add_argument('--table-only', action='store_true',
                    help='only write the table from the sweeps already there')
    ap.add_argument('--doc', default=None, metavar='PATH',
                    help='also write the study\'s page there (the table, the plot copied '
                         'beside it, the command, machine and date of every sweep)')
    args = ap.parse_args(argv)
    for f in args.families:
        try:
            scenario_names(f)
        except ParameterError as exc:
            ap.error(f'--families: {exc}')
    if args.jobs < 1:
        ap.error(f'--jobs={args.jobs} is invalid: accepted range is an integer >= 1')
    args.resume = args.resume and not args.rerun
    args.backend = scheduler.backend_of(args, ap)
    return args


def intro(args: argparse.Namespace) -> str:
    """What the study ran."""
    return ('Each strategy (family) with each safety mode: '
            + ', '.join(f'`{f}`' for f in args.families) + ' with '
            + ', '.join(f'`{m}`' for m in args.safety) + ' (`none`: the strategy alone; '
            '`layer`: our first safety layer; `filter`: the 2-D safety filter, '
            '[safety.md](safety.md)); the FD sweep of each on the full grid of its family, '
            'extended until the flow is back to ~0 or the ring is full, seed(s) '
            + ', '.join(map(str, args.seeds)) + '. Capacity in veh/h (% of the published '
            'capacity); overlap onsets / road-exit onsets over the whole FD; the share of '
            'vehicle-steps whose command the filter changed, over the FD and at the capacity '
            'point. The figure: that share against density, a panel per strategy.')


def counts(rows: list[dict]) -> str:
    """One line per safety mode: its runs and what was counted on them (the pairs found
    unsafe only with the filter: the other modes do not check the invariant)."""
    lines = []
    for mode in dict.fromkeys(r['safety'] for r in rows):
        mine = [r for r in rows if r['safety'] == mode]
        unsafe = (f', {sum(r["unsafe_pairs"] for r in mine)} unsafe pairs'
                  if mode == 'filter' else '')
        lines.append(f'- `{mode}`: {sum(r["runs"] for r in mine)} runs, '
                     f'{sum(r["crashes"] for r in mine)} overlap onsets, '
                     f'{sum(r["road_exits"] for r in mine)} road-exit onsets{unsafe}.')
    return '\n'.join(lines) + '\n'


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    os.makedirs(args.out, exist_ok=True)
    if not args.table_only:
        run_sweeps(args)
    fds = load(args.out, args.families, args.safety)
    rows = summary(fds)
    if not rows:
        print(f'safety_table: no sweeps in {args.out}', file=sys.stderr)
        return 1
    write_csv(os.path.join(args.out, 'safety.csv'), COLUMNS, rows)
    text = markdown(rows, args.safety)
    with open(os.path.join(args.out, 'safety.md'), 'w') as fh:
        fh.write(text)
    png = os.path.join(args.out, 'filter_changes.png')
    plot_changes(fds, png)
    print('\n' + text)
    print(f'wrote {args.out}/safety.csv, safety.md and filter_changes.png')
    if args.doc:
        figures = [(png, 'filter_changes.png')] if os.path.isfile(png) else []
        pages.write_page(args.doc, 'What safety costs, per strategy', pages.command_line(
            'tf_core.studies.safety_table', argv), intro(args), figures,
            text + '\n' + counts(rows),
            [folder(args.out, family, safety) for family, safety in fds])
        print(f'wrote {args.doc}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
