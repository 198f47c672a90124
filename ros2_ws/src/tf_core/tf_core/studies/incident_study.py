"""Flowing around things: broken-down vehicles and the authors' lane-drop block, with and
without passing, beside SUMO's three lanes with the same stopped vehicles (make incidents).

Every curve is an FD sweep of :mod:`tf_core.studies.experiment` (our vehicles) or of
:mod:`tf_core.baseline` (SUMO), run into ``OUT/<slug>/`` and kept when that folder already
holds a complete sweep of the same options (unless ``--rerun``):

* the incident study: the nominal-nudging ring of ``authors2019`` with the safety filter,
  with and without ``+passing``, 0, 1, 3 and 5 vehicles stopped from step
  :data:`INCIDENT_STEP` on (vehicles 0, 10, 20, 30, 40: spread over the initial zones), the
  flow measured over the last 1500 of 6000 steps; the same for family ``paper`` with 0 and
  1; and SUMO's strongest lane-based model (``sumo_krauss_tau0.65``) with the same vehicle
  ids stopped at the same step, lane changing on;
* the lane-drop block (0.25 L x 3.0 m against the right edge), with and without passing,
  and SUMO with the right lane closed over the same 250 m;
* what passing costs on the incident-free ring: the four scenarios' FDs of ``authors2019``
  with the filter, with and without passing, on the headline's seeds.

It writes ``incidents.csv`` (per curve and density: mean flow over seeds, min, max, and the
ratio to the incident-free flow of the same family without passing), ``passing_cost.csv``
(the four capacities), ``incidents.md`` (the tables) and ``incidents.png`` /
``lanedrop.png``. The passing parameters were chosen on authors2019 nominal nudging, seeds
1-3, vehicle 0 stopped at step 500 (docs/model.md, "Passing"); the study's seeds, step,
stopped vehicles, the paper family and the lane drop are cases they were not chosen on.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import textwrap

from ..params import scenario_names
from . import experiment, pages, scheduler
from .fd_table import read_rows, write_csv

FAMILY, SCENARIO = 'authors2019', 'nominal_nudging'
INCIDENT_STEP = 1000
STOPPED = {0: (), 1: (0,), 3: (0, 10, 20), 5: (0, 10, 20, 30, 40)}
GRID = (50, 100, 150, 200, 250, 300, 350, 400)
SUMO_MODEL = 'sumo_krauss_tau0.65'
PAPER_STOPPED = (0, 1)
COLUMNS = ('curve', 'engine', 'family', 'passing', 'stopped', 'lane_drop', 'density_veh_km',
           'flow_veh_h', 'flow_min_veh_h', 'flow_max_veh_h', 'seeds',
           'reference_flow_veh_h', 'vs_reference_pct', 'crashes', 'road_exits',
           'unsafe_pairs')
COST_COLUMNS = ('scenario', 'capacity_veh_h', 'passing_capacity_veh_h', 'change_pct',
                'critical_density_veh_km', 'passing_critical_density_veh_km', 'crashes',
                'road_exits')


def incident_argv(stopped: int, lane_drop: bool, step: int) -> list[str]:
    """The sweep options of ``stopped`` vehicles stopped at ``step`` (and the lane-drop
    block)."""
    out = []
    if STOPPED[stopped]:
        out += ['--incident', f'{step}:{",".join(map(str, STOPPED[stopped]))}']
    return out + (['--lane-drop'] if lane_drop else [])


def curves() -> list[dict]:
    """Every curve of the study: its slug, engine and settings."""
    out = []
    for family in (FAMILY, 'paper'):
        for passing in (False, True):
            counts = STOPPED if family == FAMILY else PAPER_STOPPED
            cases = [(k, False) for k in counts] + ([(0, True)] if family == FAMILY else [])
            for stopped, drop in cases:
                name = family + ('+passing' if passing else '')
                slug = f'{name}_{"lanedrop" if drop else f"stopped{stopped}"}'
                out.append({'slug': slug, 'engine': 'batch', 'family': name,
                            'passing': passing, 'stopped': stopped, 'lane_drop': drop})
    for stopped, drop in [(k, False) for k in STOPPED] + [(0, True)]:
        slug = f'{SUMO_MODEL}_{"lanedrop" if drop else f"stopped{stopped}"}'
        out.append({'slug': slug, 'engine': 'sumo', 'family': SUMO_MODEL, 'passing': False,
                    'stopped': stopped, 'lane_drop': drop})
    return out


def run_sweeps(args: argparse.Namespace) -> None:
    """Run every curve's sweep (and the two cost sweeps) not already complete: our sweeps
    all at once on the backend, then SUMO's (one command each, on local processes)."""
    common = (['--seeds', *map(str, args.seeds), '--grid', *map(str, args.grid),
               '--no-extend', '--no-refine']
              + (['--steps', str(args.steps), '--window', str(args.window)]
                 if args.steps else []))
    plans = []
    for c in curves():
        out = os.path.join(args.out, c['slug'])
        extra = incident_argv(c['stopped'], c['lane_drop'], args.incident_step)
        if c['engine'] == 'batch':
            plans.append((f'incident_study: {c["slug"]}',
                          ['--family', c['family'], '--scenarios', SCENARIO, '--safety',
                           'filter', '--out', out] + common + extra))
    for name in (FAMILY, FAMILY + '+passing'):
        plans.append((f'incident_study: FD of {name}',
                       ['--family', name, '--safety', 'filter', '--seeds',
                        *map(str, args.cost_seeds), '--out',
                        os.path.join(args.out, f'fd_{name}')]
                       + (['--quick'] if args.quick else [])))
    experiment.run_kept(plans, args.rerun, args.backend, 'incident_study')
    for c in curves():
        if c['engine'] == 'sumo':
            out = os.path.join(args.out, c['slug'])
            argv = (['--models', SUMO_MODEL, '--out', out, '--ours',
                     os.path.join(out, 'none.csv'), '--jobs', str(args.jobs)] + common
                    + incident_argv(c['stopped'], c['lane_drop'], args.incident_step))
            _run_baseline_kept(argv, out, args.rerun, f'incident_study: {c["slug"]}')


def _run_baseline_kept(argv: list[str], out: str, rerun: bool, label: str) -> None:
    """The SUMO sweep ``python -m tf_core.baseline argv`` (a command of its own: the
    baseline sits above the studies) unless ``out`` holds a complete one of the same
    options."""
    if not rerun and experiment.kept(out, argv, label):
        return
    print(f'{label}: running', flush=True)
    done = subprocess.run([sys.executable, '-m', 'tf_core.baseline', *argv])
    if done.returncode != 0:
        raise RuntimeError(f'{label}: the SUMO sweep failed (exit {done.returncode})')
    experiment.mark_complete(out, argv)


def _by_density(rows: list[dict]) -> dict[float, list[dict]]:
    out: dict[float, list[dict]] = {}
    for r in rows:
        out.setdefault(r['density_veh_km'], []).append(r)
    return out


def table(out: str) -> list[dict]:
    """The rows of incidents.csv from the sweeps in ``out``."""
    found = {c['slug']: (c, read_rows(os.path.join(out, c['slug'], 'fd.csv')))
             for c in curves()}
    reference = {}
    for c, rows in found.values():
        if not c['passing'] and c['stopped'] == 0 and not c['lane_drop']:
            reference[c['family']] = {d: sum(r['flow_veh_h'] for r in rs) / len(rs)
                                      for d, rs in _by_density(rows).items()}
    table = []
    for slug, (c, rows) in found.items():
        base = c['family'].replace('+passing', '')
        for d, rs in sorted(_by_density(rows).items()):
            flows = [r['flow_veh_h'] for r in rs]
            ref = reference[base].get(d)
            mean = sum(flows) / len(flows)
            table.append({
                'curve': slug, 'engine': c['engine'], 'family': c['family'],
                'passing': c['passing'], 'stopped': c['stopped'],
                'lane_drop': c['lane_drop'], 'density_veh_km': d, 'flow_veh_h': mean,
                'flow_min_veh_h': min(flows), 'flow_max_veh_h': max(flows),
                'seeds': len(rs), 'reference_flow_veh_h': ref,
                'vs_reference_pct': 100.0 * mean / ref if ref else '',
                'crashes': sum(r['crashes'] for r in rs),
                'road_exits': sum(r['road_exits'] for r in rs),
                'unsafe_pairs': sum(r['unsafe_pairs'] or 0 for r in rs
                                    if r['unsafe_pairs'] != '')})
    return table


def cost_table(out: str) -> list[dict]:
    """The four capacities of the incident-free FD with and without passing."""
    def summary(name: str) -> dict[str, dict]:
        path = os.path.join(out, f'fd_{name}', 'fd_summary.csv')
        return {r['scenario']: r for r in read_rows(path)}
    plain, passing = summary(FAMILY), summary(FAMILY + '+passing')
    rows = []
    for s in scenario_names(FAMILY):
        a, b = plain[s], passing[s]
        ca, cb = float(a['capacity_veh_h']), float(b['capacity_veh_h'])
        rows.append({'scenario': s, 'capacity_veh_h': ca, 'passing_capacity_veh_h': cb,
                     'change_pct': 100.0 * (cb / ca - 1.0),
                     'critical_density_veh_km': a['critical_density_veh_km'],
                     'passing_critical_density_veh_km': b['critical_density_veh_km'],
                     'crashes': int(a['crashes']) + int(b['crashes']),
                     'road_exits': int(a['road_exits']) + int(b['road_exits'])})
    return rows


def _critical(out: str) -> float:
    rows = [r for r in read_rows(os.path.join(out, f'fd_{FAMILY}', 'fd_summary.csv'))
            if r['scenario'] == SCENARIO]
    return float(rows[0]['critical_density_veh_km'])


def markdown(rows: list[dict], cost: list[dict], critical: float, seeds: list[int],
             cost_seeds: list[int], step: int, steps: int, window: int) -> str:
    """incidents.md: the flows after the incident, the lane drop and passing's cost."""
    def cell(slug: str, d: float) -> str:
        r = next((r for r in rows if r['curve'] == slug and r['density_veh_km'] == d), None)
        if r is None:
            return ''
        pct = (f' ({r["vs_reference_pct"]:.0f} %)' if r['vs_reference_pct'] != '' else '')
        return f'{r["flow_veh_h"]:.0f}{pct}'
    densities = sorted({r['density_veh_km'] for r in rows})
    lines = [f'Flow (veh/h) after the incident, mean of seeds {", ".join(map(str, seeds))}: '
             f'the last {window} of {steps} steps, vehicles stopped from step {step}; in '
             'brackets against the incident-free flow of the same family without passing '
             f'(authors2019\'s critical density: {critical:.0f} veh/km).', '']
    order = [c for c in curves() if not c['lane_drop']]
    head = '| density (veh/km) | ' + ' | '.join(c['slug'] for c in order) + ' |'
    lines += [head, '|---' * (len(order) + 1) + '|']
    lines += ['| ' + f'{d:.0f} | ' + ' | '.join(cell(c['slug'], d) for c in order) + ' |'
              for d in densities]
    drop = [c for c in curves() if c['lane_drop']]
    lines += ['', 'The lane-drop block (0.25 L x 3.0 m against the right edge; SUMO: the '
              'right lane closed over the same 250 m):', '',
              '| density (veh/km) | ' + ' | '.join(c['slug'] for c in drop) + ' |',
              '|---' * (len(drop) + 1) + '|']
    lines += ['| ' + f'{d:.0f} | ' + ' | '.join(cell(c['slug'], d) for c in drop) + ' |'
              for d in densities]
    lines += ['', f'What passing costs on the incident-free ring (authors2019, filter, seeds '
              f'{", ".join(map(str, cost_seeds))}):', '',
              '| scenario | capacity (veh/h) | with passing | change | critical density | '
              'with passing |', '|---|---:|---:|---:|---:|---:|']
    lines += [f'| {r["scenario"]} | {r["capacity_veh_h"]:.0f} | '
              f'{r["passing_capacity_veh_h"]:.0f} | {r["change_pct"]:+.1f} % | '
              f'{float(r["critical_density_veh_km"]):.0f} | '
              f'{float(r["passing_critical_density_veh_km"]):.0f} |' for r in cost]
    lines += ['', 'What is left: with 3 or 5 stopped vehicles a slow crowd can form behind them '
              'in which every lateral way is closed by a neighbour alongside, so nobody moves '
              'out (passing starts a move only where its next 0.5 m are free); near and above '
              'the critical density the flow past a stopped vehicle is held by what the rest '
              'of the road width carries (docs/model.md, "Passing").']
    unsafe = sum(r['crashes'] + r['road_exits'] for r in rows if r['engine'] == 'batch')
    unsafe += sum(r['unsafe_pairs'] for r in rows if r['engine'] == 'batch')
    lines += ['', f'Crashes, road exits and unsafe pairs in every run with the filter: '
              f'{unsafe}; SUMO collisions: '
              f'{sum(r["crashes"] for r in rows if r["engine"] == "sumo")}.', '']
    return '\n'.join(lines)


INTRO = (f'The ring of `{FAMILY}` ({SCENARIO}, the safety filter), with and without passing '
         '(`+passing`, docs/model.md "Passing"); vehicles 0, 10, 20, 30, 40 (as many as '
         'stopped) break down at the step named below and stay; the flow is the detector\'s '
         "over the window named below. SUMO's strongest lane-based model "
         f'(`{SUMO_MODEL}`, docs/baseline.md) runs the same vehicle ids stopped at the same '
         "step, lane changing on. The lane drop is the authors' block, 0.25 L x 3.0 m "
         'against the right edge (SUMO: the right lane closed over the same 250 m). The '
         'passing parameters were chosen on authors2019 nominal nudging, seeds 1-3, vehicle '
         '0 stopped at step 500; the seeds, the step, the 3 and 5 stopped vehicles, the '
         'paper family and the lane drop here are cases they were not chosen on. Every '
         'curve is a sweep of its own under the output folder.')


def plot(rows: list[dict], png: str, lane_drop: bool, title: str) -> None:
    """Flow against density per curve: ours solid (passing) or dashed (without), SUMO
    dotted; the incident-free curves thin."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(9, 5.5))
    colours = {0: 'black', 1: 'tab:blue', 3: 'tab:orange', 5: 'tab:red'}
    for c in curves():
        if c['family'].startswith('paper'):
            continue
        if lane_drop and not (c['lane_drop'] or c['stopped'] == 0):
            continue
        if not lane_drop and c['lane_drop']:
            continue
        pts = sorted((r['density_veh_km'], r['flow_veh_h'], r['flow_min_veh_h'],
                      r['flow_max_veh_h']) for r in rows if r['curve'] == c['slug'])
        if not pts:
            continue
        d, f, lo, hi = zip(*pts)
        style = ':' if c['engine'] == 'sumo' else ('-' if c['passing'] else '--')
        colour = 'tab:green' if c['lane_drop'] else colours[c['stopped']]
        what = 'lane drop' if c['lane_drop'] else f'{c["stopped"]} stopped'
        ax.errorbar(d, f, yerr=[[a - b for a, b in zip(f, lo)], [b - a for a, b in zip(f, hi)]],
                    fmt=style, marker='o' if c['engine'] == 'batch' else 's', ms=3,
                    color=colour, lw=1.0 if c['stopped'] == 0 and not c['lane_drop'] else 1.8,
                    capsize=2, label=f'{c["family"]}: {what}')
    ax.set_xlabel('density (veh/km)')
    ax.set_ylabel('flow (veh/h)')
    ax.set_title(textwrap.fill(title, 100), fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, ncol=2)
    fig.tight_layout()
    fig.savefig(png, dpi=110)
    plt.close(fig)


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    ap = argparse.ArgumentParser(prog='python -m tf_core.studies.incident_study',
                                 description=__doc__.split('\n\n')[0])
    ap.add_argument('--seeds', nargs='+', type=int, default=[4, 5],
                    help='seeds of the incident and lane-drop sweeps [%(default)s]')
    ap.add_argument('--cost-seeds', nargs='+', type=int, default=[1, 2],
                    help="seeds of the incident-free FDs (the headline's) [%(default)s]")
    ap.add_argument('--jobs', type=int, default=os.cpu_count() or 1,
                    help='parallel worker processes [%(default)s]')
    scheduler.add_options(ap)
    ap.add_argument('--out', default='results/incidents', help='output folder [%(default)s]')
    ap.add_argument('--rerun', action='store_true',
                    help='rerun the sweeps even where complete ones are kept (every run: '
                         'implies --no-resume)')
    ap.add_argument('--table-only', action='store_true',
                    help='only write the tables and plots from the sweeps in --out')
    ap.add_argument('--doc', default=None, metavar='PATH',
                    help='also write the study\'s page there (the tables, the plots copied '
                         'beside it, stamped with the command, machine and date)')
    ap.add_argument('--quick', action='store_true',
                    help='smoke run: n = 50 150 250, K = 600 (window 300), the incidents at '
                         'step 100, one seed, the incident-free FDs of fd_sweep --quick')
    args = ap.parse_args(argv)
    if args.jobs < 1:
        ap.error(f'--jobs={args.jobs} is invalid: accepted range is an integer >= 1')
    if args.rerun:
        args.resume = False
    args.backend = scheduler.backend_of(args, ap)
    args.grid, args.steps, args.window, args.incident_step = GRID, None, None, INCIDENT_STEP
    if args.quick:
        args.grid, args.steps, args.window, args.incident_step = (50, 150, 250), 600, 300, 100
        args.seeds, args.cost_seeds = args.seeds[:1], args.cost_seeds[:1]
    return args


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    os.makedirs(args.out, exist_ok=True)
    command = pages.command_line('tf_core.studies.incident_study', argv)
    if not args.table_only:
        run_sweeps(args)
    try:
        rows, cost, critical = table(args.out), cost_table(args.out), _critical(args.out)
    except FileNotFoundError as err:
        print(f'incident_study: error: a sweep is missing ({err}); run without --table-only',
              file=sys.stderr)
        return 1
    write_csv(os.path.join(args.out, 'incidents.csv'), COLUMNS, rows)
    write_csv(os.path.join(args.out, 'passing_cost.csv'), COST_COLUMNS, cost)
    text = markdown(rows, cost, critical, args.seeds, args.cost_seeds, args.incident_step,
                    args.steps or 6000, args.window or 1500)
    with open(os.path.join(args.out, 'incidents.md'), 'w') as fh:
        fh.write(text)
    seeds = ', '.join(map(str, args.seeds))
    plot(rows, os.path.join(args.out, 'incidents.png'), False,
         f'{FAMILY} {SCENARIO} with the filter: vehicles stopped from step '
         f'{args.incident_step}, '
         f'with passing (solid) and without (dashed); SUMO {SUMO_MODEL} (dotted); seeds '
         f'{seeds}')
    plot(rows, os.path.join(args.out, 'lanedrop.png'), True,
         f'the lane-drop block (0.25 L x 3.0 m): {FAMILY} with passing (solid) and without '
         f'(dashed); SUMO {SUMO_MODEL} with the right lane closed (dotted); seeds {seeds}')
    print('\n' + text)
    print(f'wrote {args.out}/incidents.csv, passing_cost.csv, incidents.md, incidents.png, '
          'lanedrop.png')
    if args.doc:
        pages.write_page(args.doc, 'Flowing around things: incidents and the lane-drop block',
                         command, INTRO,
                         [(os.path.join(args.out, name), name)
                          for name in ('incidents.png', 'lanedrop.png')], text,
                         [os.path.join(args.out, c['slug']) for c in curves()]
                         + [os.path.join(args.out, f'fd_{name}')
                            for name in (FAMILY, FAMILY + '+passing')])
        print(f'wrote {args.doc}')
    bad = sum(r['crashes'] + r['road_exits'] + r['unsafe_pairs'] for r in rows
              if r['engine'] == 'batch')
    if bad:
        print(f'WARNING: {bad} crash, road-exit or unsafe-pair events with the filter',
              file=sys.stderr)
        return 1
    return 0


if __name__ == '__main__':
    sys.exit(main())
