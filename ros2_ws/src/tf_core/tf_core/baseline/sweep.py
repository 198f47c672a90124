"""The baseline sweep: every SUMO model over our n grid, refined around its peak.

For each model it runs the n grid (50..450 step 50, the n that fit three lanes), then, round
after round, every n within ``--refine-span`` of the current peak on a ``--refine-step``
grid (10 veh/km: lane-based capacities lie at 100-150 veh/km, between two points of the
coarse grid), and extends the grid while flow has not returned to ~0 and the vehicles still
fit. Every point runs for every seed. It writes into ``--out``: ``fd.csv`` and
``fd_summary.csv`` (the columns of our own sweep's), ``sublane_lateral.csv`` and
``sublane_lateral_hist.csv`` (how lane-free the sublane model is, see
:mod:`tf_core.baseline.lateral`), ``sweep.json`` (SUMO version, wall time, machine load)
and ``fd_compare.png`` (see :mod:`tf_core.baseline.plot`).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import sys
import time
from dataclasses import dataclass
from functools import lru_cache
from typing import Callable

from ..params import Incident, Measurement, Obstacle, ParameterError, Road, lane_drop
from ..sim.options import incident_options, incidents_of
from ..studies import scheduler
from ..studies.experiment import INCIDENT_COLUMNS, incident_label, mean_flow, peak_and_jam, \
    summarise
from ..studies.fd_table import FD_COLUMNS, SUMMARY_COLUMNS, read_rows, write_csv
from ..studies.pages import command_line, record
from . import SumoMissing, require_sumo
from .lateral import lateral_spread
from .models import CLAIM2, BaselineModel, model_by_name, model_names
from .sumo_run import LATERAL_BIN, fits, run_sumo

FAMILY = 'sumo_baseline'
LATERAL_COLUMNS = ('scenario', 'n', 'seed', 'density_veh_km', 'flow_veh_h', 'lateral_std_m',
                   'near_centre_share', 'streams', 'occupied_width_share',
                   'mean_vehicle_range_m')
HIST_COLUMNS = ('scenario', 'n', 'seed', 'y_low_m', 'y_high_m', 'share')


@dataclass(frozen=True)
class Job:
    """One SUMO run of the sweep (steps of Measurement.time_step s)."""

    model: str
    n: int
    seed: int
    steps: int
    window: int
    incidents: tuple[Incident, ...] = ()
    lane_drop: bool = False


@dataclass(frozen=True)
class Plan:
    """How the n grid of one model grows.

    Attributes:
        grid: the first numbers of vehicles (on the 1 km ring, n = density in veh/km).
        grid_step: step of the extension past the grid's end, vehicles.
        refine_step: step of the grid around the peak, vehicles.
        refine_span: the refined grid reaches this many vehicles either side of the peak.
        jam_fraction: flow <= this fraction of the capacity counts as back to ~0.
        refine: whether to refine around the peak.
        extend: whether to extend past the grid's end until flow is ~0.
    """

    grid: tuple[int, ...]
    grid_step: int = 50
    refine_step: int = 10
    refine_span: int = 40
    jam_fraction: float = 0.02
    refine: bool = True
    extend: bool = True


def next_points(flows: dict[int, float], plan: Plan, fits_n: Callable[[int], bool]) -> list[int]:
    """The n still to simulate for one model, given its mean flow at every n done so far."""
    if not flows:
        return [n for n in plan.grid if fits_n(n)]
    peak, _, jam = peak_and_jam(flows, plan.jam_fraction)
    wanted: set[int] = set()
    if plan.refine:
        wanted |= set(range(peak - plan.refine_span, peak + plan.refine_span + 1,
                            plan.refine_step))
    last = max(flows)
    if plan.extend and not jam:
        # The largest n up to one grid step further that still fits (the ring fills up).
        further = [n for n in range(last + plan.grid_step, last, -plan.refine_step)
                   if fits_n(n)]
        wanted |= set(further[:1])
    return sorted(n for n in wanted if n >= 1 and n not in flows and fits_n(n))


def job_block(job: Job) -> tuple[Obstacle, ...]:
    """Our lane-drop block on the job's ring, where the job closes the right lane."""
    length = model_by_name(job.model).ring.length
    return (lane_drop(Road(length=length)),) if job.lane_drop else ()


def job_model(job: Job) -> BaselineModel:
    """The job's model, with the right lane closed where our lane-drop block stands."""
    model = model_by_name(job.model)
    if not job.lane_drop:
        return model
    block = job_block(job)[0]
    stretch = (block.x - 0.5 * block.length, block.x + 0.5 * block.length)
    return dataclasses.replace(model, ring=dataclasses.replace(model.ring, closed=stretch))


def run_job(job: Job) -> tuple[dict, dict | None]:
    """One run: its fd.csv row and, for the sublane model, its lateral spread."""
    model = job_model(job)
    road = Road(length=model.ring.length)
    r = run_sumo(model, job.n, job.seed, job.steps, job.window,
                 Measurement.time_step, job.incidents)
    row = {'scenario': job.model, 'family': FAMILY, 'safety': 'none',
           'engine': f'sumo-{require_sumo().version}', 'n': job.n, 'seed': job.seed,
           'steps': job.steps, 'density_veh_km': r.density_veh_km, 'flow_veh_h': r.flow_veh_h,
           'space_mean_flow_veh_h': r.space_mean_flow_veh_h,
           'mean_speed_m_s': r.mean_speed_m_s, 'detector_crossings': r.detector_crossings,
           'crashes': r.crashes, 'road_exits': 0, 'wall_time_s': round(r.wall_time_s, 3),
           'incidents': incident_label(job.incidents, job_block(job), road)}
    if r.lateral_y is None:
        return row, None
    spread = lateral_spread(r.lateral_y, model.ring.width, LATERAL_BIN)
    return row, {**{k: row[k] for k in ('scenario', 'n', 'seed', 'density_veh_km',
                                         'flow_veh_h')}, **spread}


def sweep(models: list[str], plan: Plan, seeds: list[int], steps: int, window: int,
          backend: scheduler.Backend, out: str, incidents: tuple[Incident, ...] = (),
          lane_drop: bool = False) -> tuple[list[dict], list[dict]]:
    """Run the adaptive grid of every model on the backend (its journal: ``out/runs/``),
    with the incidents and the lane-drop closure, if any, in every run; (fd rows, lateral
    rows), sorted."""
    rows: list[dict] = []
    lateral: list[dict] = []
    rounds = 0

    @lru_cache(maxsize=None)
    def fits_n(name: str, n: int) -> bool:
        needed = max((v for inc in incidents for v in inc.vehicles), default=-1)
        return n > needed and fits(job_model(Job(name, n, 0, steps, window, incidents,
                                                 lane_drop)), n, seeds)

    def finished(job: Job, result: tuple[dict, dict | None]) -> str:
        row, spread = result
        rows.append(row)
        if spread is not None:
            lateral.append(spread)
        flag = '' if row['crashes'] == 0 else '  COLLISIONS'
        return (f'{row["scenario"]:<21} n={row["n"]:4d} seed={row["seed"]} '
                f'flow={row["flow_veh_h"]:7.0f} veh/h v={row["mean_speed_m_s"]:5.2f} m/s '
                f'collisions={row["crashes"]} ({row["wall_time_s"]:.1f} s){flag}')

    journal = scheduler.Journal(os.path.join(out, 'runs'))
    # libsumo runs one simulation per process
    with scheduler.Runner(backend, 'baseline', exclusive=True) as runner:
        while True:
            batch = [Job(m, n, s, steps, window, incidents, lane_drop) for m in models
                     for n in next_points({n: mean_flow(rows, m, n)
                                           for n in {r['n'] for r in rows
                                                     if r['scenario'] == m}},
                                          plan, lambda n, m=m: fits_n(m, n))
                     for s in seeds]
            if not batch:
                break
            rounds += 1
            runner.progress.write(f'round {rounds}: {len(batch)} runs '
                                  f'({", ".join(sorted({f"{j.model} n={j.n}" for j in batch}))})')
            for job in batch:
                runner.submit(run_job, job, finished, journal)
            runner.run()
    order = {m: k for k, m in enumerate(models)}

    def key(r: dict) -> tuple:
        return order[r['scenario']], r['n'], r['seed']

    return sorted(rows, key=key), sorted(lateral, key=key)


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    ap = argparse.ArgumentParser(
        prog='python -m tf_core.baseline',
        description='Claim 2 against SUMO: the fundamental diagrams of conventional '
                    'lane-based traffic (and SUMO\'s sublane model) on our 1 km ring, '
                    'with our vehicles, our detector and K = 6000 steps of 0.2 s.',
        epilog='Writes fd.csv, fd_summary.csv (the columns of tf_core.studies.experiment\'s), '
               'sublane_lateral.csv, sublane_lateral_hist.csv, sweep.json (SUMO version, wall '
               'time, load) and fd_compare.png into --out. Needs SUMO: eclipse-sumo and '
               'libsumo, pinned in requirements/python.txt. The full sweep with 2 seeds and '
               '--jobs 2 took 47 min on a loaded 2-core machine, three quarters of it the '
               'sublane model; --quick takes under a minute.')
    ap.add_argument('--models', nargs='+', default=list(CLAIM2), choices=model_names(),
                    metavar='MODEL', help='baselines to run: ' + ', '.join(model_names())
                    + ' [claim 2\'s: all but sumo_idm_human, the mixed-traffic check]')
    ap.add_argument('--seeds', nargs='+', type=int, default=[1],
                    help='seeds per point (initial state and SUMO --seed) [%(default)s]')
    ap.add_argument('--steps', type=int, default=None,
                    help=f'K, steps per run [{Measurement.steps}; 600 with --quick]')
    ap.add_argument('--window', type=int, default=None,
                    help=f'flow over the last WINDOW steps [{Measurement.window}; 300 with '
                         '--quick]')
    ap.add_argument('--grid', nargs='+', type=int, default=None,
                    help='first numbers of vehicles (default: 50 100 ... 450; those that do '
                         'not fit three lanes are left out)')
    ap.add_argument('--grid-step', type=int, default=50,
                    help='step of the extension past the grid\'s end [%(default)s]')
    ap.add_argument('--refine-step', type=int, default=10,
                    help='step of the refined grid around each peak [%(default)s]')
    ap.add_argument('--refine-span', type=int, default=40,
                    help='the refined grid spans the peak +- this many vehicles '
                         '[%(default)s]')
    ap.add_argument('--no-refine', dest='refine', action='store_false',
                    help='do not refine around the peak')
    ap.add_argument('--no-extend', dest='extend', action='store_false',
                    help='do not extend the grid until flow is back to ~0')
    ap.add_argument('--jam-fraction', type=float, default=0.02,
                    help='flow <= this fraction of capacity counts as "back to ~0" '
                         '[%(default)s]')
    ap.add_argument('--jobs', type=int, default=1,
                    help='parallel SUMO processes (libsumo runs one simulation per process) '
                         '[%(default)s]')
    scheduler.add_options(ap)
    ap.add_argument('--out', default='results/baseline', help='output folder [%(default)s]')
    ap.add_argument('--ours', default='results/fd.csv',
                    help='our own fd.csv, drawn beside the baselines when it exists '
                         '[%(default)s]')
    ap.add_argument('--quick', action='store_true',
                    help='smoke run: n = 50 150 250, K = 600, window 300 (unless given), one '
                         'seed, no refinement, no extension')
    ap.add_argument('--table-only', action='store_true',
                    help='run nothing: write the summary, the plot (and the page) from the '
                         'CSVs in --out')
    ap.add_argument('--doc', default=None, metavar='PATH',
                    help='also write the sweep\'s page there (its tables, the plot copied '
                         'beside it, the command, machine and date that made them)')
    incident_options(ap)
    args = ap.parse_args(argv)
    try:
        args.incidents = incidents_of(args, Road())['incidents']
    except ParameterError as exc:
        ap.error(str(exc))
    if args.lane_drop and any(model_by_name(m).sublane for m in args.models):
        ap.error('--lane-drop closes the right lane: it needs the lane-based models (not '
                 'the sublane model)')
    if args.quick:
        args.grid = args.grid or [50, 150, 250]
        args.steps = 600 if args.steps is None else args.steps
        args.window = 300 if args.window is None else args.window
        args.seeds = args.seeds[:1]
        args.refine = args.extend = False
    args.steps = Measurement.steps if args.steps is None else args.steps
    args.window = Measurement.window if args.window is None else args.window
    args.grid = sorted(set(args.grid or range(50, 451, 50)))
    if not 0 < args.window < args.steps:
        ap.error(f'--window={args.window} is invalid: accepted range is [1, {args.steps - 1}]')
    if args.jobs < 1:
        ap.error(f'--jobs={args.jobs} is invalid: accepted range is an integer >= 1')
    args.backend = scheduler.backend_of(args, ap)
    if any(n < 1 for n in args.grid) or args.grid_step < 1 or args.refine_step < 1:
        ap.error('--grid values, --grid-step and --refine-step must be >= 1')
    if args.refine_span < 0:
        ap.error(f'--refine-span={args.refine_span} is invalid: accepted range is >= 0')
    if not 0 <= args.jam_fraction < 1:
        ap.error(f'--jam-fraction={args.jam_fraction} is invalid: accepted range is [0, 1)')
    return args


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    paths = {name: os.path.join(args.out, name) for name in
             ('fd.csv', 'fd_summary.csv', 'sublane_lateral.csv', 'sublane_lateral_hist.csv',
              'sweep.json', 'fd_compare.png')}
    command = command_line('tf_core.baseline', argv)
    if args.table_only:
        return from_tables(args, command, paths)
    try:
        sumo = require_sumo()
    except SumoMissing as err:
        print(f'error: {err}', file=sys.stderr)
        return 2
    os.makedirs(args.out, exist_ok=True)
    plan = Plan(tuple(args.grid), args.grid_step, args.refine_step, args.refine_span,
                args.jam_fraction, args.refine, args.extend)
    print(f'baseline: SUMO {sumo.version}, models={" ".join(args.models)}, grid={args.grid} '
          f'(refined by {args.refine_step if args.refine else "-"}), seeds={args.seeds}, '
          f'K={args.steps}, window={args.window}, on {args.backend.describe()}', flush=True)
    load_before = os.getloadavg()
    start = time.perf_counter()
    rows, lateral = sweep(args.models, plan, args.seeds, args.steps, args.window, args.backend,
                          args.out, args.incidents, args.lane_drop)
    wall = time.perf_counter() - start
    summary = summarise(rows, args.models, args.jam_fraction)
    write_csv(paths['fd.csv'], FD_COLUMNS + (INCIDENT_COLUMNS if args.incidents
                                             or args.lane_drop else ()), rows)
    record(args.out, command, wall)
    write_csv(paths['fd_summary.csv'], SUMMARY_COLUMNS, summary)
    write_csv(paths['sublane_lateral.csv'], LATERAL_COLUMNS, lateral)
    write_csv(paths['sublane_lateral_hist.csv'], HIST_COLUMNS,
              [{**{k: s[k] for k in ('scenario', 'n', 'seed')}, 'y_low_m': lo,
                'y_high_m': hi, 'share': share} for s in lateral for lo, hi, share in s['hist']])
    info = {'sumo_version': sumo.version, 'models': args.models, 'seeds': args.seeds,
            'steps': args.steps, 'window': args.window, 'backend': args.backend.describe(),
            'runs': len(rows), 'wall_time_s': round(wall, 1),
            'run_time_sum_s': round(sum(r['wall_time_s'] for r in rows), 1),
            'cpu_count': os.cpu_count(), 'loadavg_start': load_before,
            'loadavg_end': os.getloadavg()}
    with open(paths['sweep.json'], 'w') as fh:
        json.dump(info, fh, indent=1)
    from .plot import plot_compare
    plot_compare(rows, lateral, args.ours if os.path.exists(args.ours) else None,
                 paths['fd_compare.png'])
    print_summary(summary)
    print(f'\nwrote {", ".join(paths.values())} ({len(rows)} runs, wall {wall:.1f} s, load '
          f'average {load_before[0]:.2f} at the start, {info["loadavg_end"][0]:.2f} at the end)')
    if args.doc:
        write_doc(args, command, rows, summary, lateral, paths['fd_compare.png'])
    return 0


def print_summary(summary: list[dict]) -> None:
    print(f'\n{"baseline":<22} {"capacity":>9} {"crit. dens.":>12} {"max dens.":>10} '
          f'{"collisions":>10}')
    for s in summary:
        mark = '' if s['max_density_observed'] else '>='
        print(f'{s["scenario"]:<22} {s["capacity_veh_h"]:>9.0f} '
              f'{s["critical_density_veh_km"]:>12.0f} {mark:>2}{s["max_density_veh_km"]:>8.0f} '
              f'{s["crashes"]:>10}')


def write_doc(args: argparse.Namespace, command: str, rows: list[dict], summary: list[dict],
              lateral: list[dict], png: str) -> None:
    """The sweep's page at ``args.doc`` (with our own FDs from ``--ours``, when there)."""
    from .page import write
    ours = read_rows(args.ours) if os.path.exists(args.ours) else []
    write(args, command, rows, summary, lateral, ours, png)
    print(f'wrote {args.doc}')


def from_tables(args: argparse.Namespace, command: str, paths: dict[str, str]) -> int:
    """``--table-only``: the summary, the plot and the page from the CSVs of a sweep."""
    from . import plot
    if not os.path.isfile(paths['fd.csv']):
        print(f'error: no {paths["fd.csv"]}; run without --table-only', file=sys.stderr)
        return 1
    rows = read_rows(paths['fd.csv'])
    models = [m for m in args.models if any(r['scenario'] == m for r in rows)]
    summary = summarise(rows, models, args.jam_fraction)
    write_csv(paths['fd_summary.csv'], SUMMARY_COLUMNS, summary)
    lateral = (plot.read_rows(paths['sublane_lateral.csv'])
               if os.path.isfile(paths['sublane_lateral.csv']) else [])
    hist = plot.read_rows(paths['sublane_lateral_hist.csv']) if lateral else None
    plot.plot_compare(rows, lateral, args.ours if os.path.exists(args.ours) else None,
                      paths['fd_compare.png'], hist)
    print_summary(summary)
    print(f'\nwrote {paths["fd_summary.csv"]}, {paths["fd_compare.png"]}')
    if args.doc:
        write_doc(args, command, rows, summary, lateral, paths['fd_compare.png'])
    return 0


if __name__ == '__main__':
    sys.exit(main())
