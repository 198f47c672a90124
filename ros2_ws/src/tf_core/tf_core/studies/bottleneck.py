"""The bottleneck study (``make bottleneck``, ``python -m tf_core.baseline.bottleneck``;
docs/roads.md): on-ramps, local widening and a lane drop, lane-free and in SUMO's lanes,
from demand ramps. (SUMO's runs come from :mod:`tf_core.baseline.bottleneck`, above this
layer; ``python -m tf_core.studies.bottleneck`` runs the lane-free cases alone.)

Each case is an open road of ``tf_core.params.road_names`` (or one derived from it) fed by
an upstream demand that rises linearly and then holds, the on-ramps by a constant demand.
Each run is measured by our detectors (:mod:`tf_core.sim.road_measure`):

* **breakdown**: the first interval at which the space-mean speed at the detector just
  upstream of the bottleneck falls below ``BREAKDOWN_SHARE`` of its free-flow speed (its
  median over the run's first ``FREE_FLOW_MIN`` minutes) and stays below for
  ``BREAKDOWN_HOLD`` intervals;
* **capacity**: the largest flow over ``WINDOW`` consecutive intervals (5 min) at the
  detector downstream of the bottleneck, ending before breakdown (the largest flow held
  before queues grow; with no breakdown, the largest of the run: the bottleneck held all
  that came, which the entry's own limit then bounds);
* **queue discharge flow**: the mean flow downstream over the intervals from ``WINDOW``
  intervals after breakdown to the end of the run in which the upstream detector is still
  congested (the capacity drop is 1 - discharge / capacity);
* **the entry's own limit**: the largest 5-minute rate at which vehicles entered from
  upstream, in each run and in the plain road's (no bottleneck) under a demand far above
  it.

Writes into ``--out`` (default ``results/bottleneck``): ``runs.csv`` (one row per case and
seed), ``summary.csv`` (per case: mean, min and max over seeds), ``series.csv`` (per run
and interval: demand, flow and speed up- and downstream, entry queue), ``bottleneck.md``
(the tables and the paper's claim judged), ``series.png`` and ``heatmap_breakdown.png``
(a breakdown and its recovery, lane-free and in SUMO), ``breakdown_runs.pkl`` (the heat
map's runs, so that ``--table-only`` redraws it), ``study.json`` and ``made.json``
(:func:`tf_core.studies.pages.record`). ``--doc PATH`` writes the study's page
(docs/roads.md: the open road, how to run it, the figures and tables);
``--table-only`` redraws the tables, plots and page from the runs kept in ``--out``.

The runs are tasks of :mod:`tf_core.studies.scheduler` (local processes with ``--jobs``,
a Dask cluster with ``--dask-workers`` or ``--scheduler``); each result is kept in the
journal ``--out/runs/`` as it arrives, and a study started again takes the runs found
there (``--no-resume`` runs them all).
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import pickle
import sys
import time
from dataclasses import dataclass

import numpy as np

from ..params import Scenario, load_scenario
from ..road.profile import widening
from ..sim import open_road
from ..sim.boundaries import cumulative_demand
from ..sim.road_measure import RoadMeasure
from . import pages, road_report, scheduler

FAMILY = 'authors2019+passing'
SUMO_MODELS = ('sumo_krauss_tau1.0', 'sumo_krauss_tau0.65')
WINDOW = 5              # intervals (of the detectors' 60 s): the capacity's 5 minutes
FREE_FLOW_MIN = 10.0    # min: the free-flow speed is the median over the first minutes
BREAKDOWN_SHARE = 0.7   # of the free-flow speed
BREAKDOWN_HOLD = 5      # intervals the speed stays below for a breakdown
UPSTREAM_X = 1750.0     # m: the detector upstream of every bottleneck (at x = 2000 m)
DOWNSTREAM_X = 3000.0   # m: the detector downstream of every bottleneck
RAMP_DEMAND = 2000.0    # veh/h at the on-ramp


@dataclass(frozen=True)
class Case:
    """One road of the study: its name, the preset it derives from, the widening (m) over
    the merge zone, and the demand ramp (veh/h) of the lane-free and the lane runs."""

    name: str
    preset: str
    widen: float = 0.0
    ramp: bool = True


CASES = (
    Case('onramp', 'motorway_onramp'),
    Case('onramp_widened_1.7', 'motorway_onramp', 1.7),
    Case('onramp_widened_3.4', 'motorway_onramp', 3.4),
    Case('lanedrop', 'motorway_lanedrop', ramp=False),
    Case('plain', 'motorway_lanedrop', ramp=False),
)
# The widening: over the merge zone [2000, 2300] m and its taper, 100 m on either side
# with 100 m tapers (motorway_onramp_widened's, 1.7 m there).
WIDEN_START, WIDEN_END, WIDEN_TAPER = 2000.0, 2400.0, 100.0
# veh/h: the upstream demand rises from the first to the second over the first
# RAMP_SHARE of a run (60 min), then holds; lane-free and in SUMO's lanes
LANE_FREE_DEMAND = (6000.0, 20000.0)
SUMO_DEMAND = (2000.0, 9000.0)
RUN_MIN, RAMP_SHARE = 60.0, 2.0 / 3.0
# The breakdown and recovery of the heat map: up to the peak over the first 2/5 of the
# run, down again over the next 2/5, the last fifth at the low demand
TRIANGLE = {'lane_free': (6000.0, 17000.0), 'sumo': (2000.0, 7500.0)}
TRIANGLE_SHARES = (0.4, 0.8)


def scenario(case: Case, demand: tuple[float, float], minutes: float = RUN_MIN,
             profile: list[list[float]] | None = None) -> Scenario:
    """The case's open road with the upstream demand ramp (veh/h) and ``minutes`` long."""
    base = load_scenario(case.preset, FAMILY)
    t = base.measurement.time_step
    steps = int(round(minutes * 60.0 / t))
    road: dict = {'profile': []}
    if case.widen:
        road['profile'] = [list(p) for p in widening(base.road.width, WIDEN_START,
                                                     WIDEN_END, case.widen, WIDEN_TAPER)]
    elif case.preset == 'motorway_lanedrop' and case.name != 'plain':
        road['profile'] = [list(p) for p in base.road.profile]
    upstream = profile or [[0.0, demand[0]], [RAMP_SHARE * minutes * 60.0, demand[1]]]
    groups = {'road': road, 'measurement': {'steps': steps, 'window': steps},
              'demand': {'upstream': upstream,
                         'ramps': [[[0.0, RAMP_DEMAND]]] if case.ramp else []}}
    return load_scenario(case.preset, FAMILY, **groups).replace(name=case.name)


def analyse(measure, time_step: float) -> dict:
    """Breakdown, capacity, discharge and entry figures of one run's measurement."""
    m = measure
    det = list(m.detector_x)
    up, down = det.index(UPSTREAM_X), det.index(DOWNSTREAM_X)
    interval_min = m.interval_s / 60.0
    speed_up = m.space_mean_speed[up]
    flow_down = m.flow_veh_h[down]
    n_free = min(max(1, int(FREE_FLOW_MIN / interval_min)), speed_up.size - 1)
    free = float(np.nanmedian(speed_up[:n_free]))
    slow = np.nan_to_num(speed_up, nan=0.0) < BREAKDOWN_SHARE * free
    breakdown = None
    for i in range(n_free, slow.size - BREAKDOWN_HOLD + 1):
        if slow[i:i + BREAKDOWN_HOLD].all():
            breakdown = i
            break
    rolling = np.convolve(flow_down, np.ones(WINDOW) / WINDOW, mode='valid')
    ends = np.arange(WINDOW - 1, flow_down.size)            # the last interval of each
    held = rolling[ends < breakdown] if breakdown is not None else rolling
    capacity = float(held.max()) if held.size else float('nan')
    discharge = float('nan')
    if breakdown is not None:
        after = np.arange(flow_down.size) >= breakdown + WINDOW
        congested = after & slow
        if congested.any():
            discharge = float(flow_down[congested].mean())
    entry = np.convolve(m.entries[0] * 3600.0 / m.duration_s, np.ones(WINDOW) / WINDOW,
                        mode='valid')
    return {'free_speed_m_s': free, 'breakdown_min': breakdown * interval_min
            if breakdown is not None else float('nan'),
            'capacity_veh_h': capacity, 'discharge_veh_h': discharge,
            'capacity_drop_pct': 100.0 * (1.0 - discharge / capacity)
            if np.isfinite(discharge) else float('nan'),
            'entry_max_veh_h': float(entry.max()), 'max_entry_queue': int(m.queue[:, 0].max())}


@dataclass(frozen=True)
class Job:
    """One run: a case on an engine (``lane_free`` or a SUMO model), a seed, ``minutes``
    long; ``triangle``: the demand up and down again (the heat map's run)."""

    case: Case
    engine: str
    seed: int
    minutes: float = RUN_MIN
    triangle: bool = False


def _demand(job: Job) -> tuple[float, float]:
    return LANE_FREE_DEMAND if job.engine == 'lane_free' else SUMO_DEMAND


def _triangle_profile(job: Job) -> list[list[float]]:
    low, high = TRIANGLE['lane_free' if job.engine == 'lane_free' else 'sumo']
    up, down = (share * job.minutes * 60.0 for share in TRIANGLE_SHARES)
    return [[0.0, low], [up, high], [down, low]]


def job_scenario(job: Job) -> Scenario:
    """The scenario a job runs."""
    return scenario(job.case, _demand(job), job.minutes,
                    _triangle_profile(job) if job.triangle else None)


def run_job(job: Job, lanes=None) -> dict:
    """Run one job (a task of the study's :class:`scheduler.Runner`); its analysis, counts
    and series, and when ``job.triangle`` its measurement for the heat map
    (:meth:`RoadMeasure.to_plain`). ``lanes(scenario, engine, seed)``: the run of a SUMO
    model (:func:`tf_core.baseline.bottleneck.sumo_runner`), for jobs whose engine is not
    ``lane_free``."""
    s = job_scenario(job)
    start = time.perf_counter()
    if job.engine == 'lane_free':
        r = open_road.run(s, job.seed)
        safety = {'crashes': r.crashes, 'road_exits': r.road_exits,
                  'unsafe_pairs': r.unsafe_pairs, 'vehicle_steps': r.vehicle_steps}
    else:
        r = lanes(s, job.engine, job.seed)
        safety = {'crashes': r.crashes, 'road_exits': 0, 'unsafe_pairs': 0,
                  'vehicle_steps': 0}
    out = {'case': job.case.name, 'engine': job.engine, 'seed': job.seed,
           'widen_m': job.case.widen, 'arrived': sum(r.arrived), 'entered': sum(r.entered),
           'queued': sum(r.queued), 'left': r.left, **safety,
           'wall_time_s': time.perf_counter() - start, **analyse(r.measure, s.measurement
                                                                 .time_step)}
    out['series'] = _series(r.measure, s)
    if job.triangle:
        out['measure'] = r.measure.to_plain()
    return out


def _series(m, s: Scenario) -> list[dict]:
    det = list(m.detector_x)
    up, down = det.index(UPSTREAM_X), det.index(DOWNSTREAM_X)
    rows, t0 = [], 0.0
    per = m.interval_steps
    for i, dur in enumerate(m.duration_s):
        demand = (cumulative_demand(s.demand.upstream, t0 + dur)
                  - cumulative_demand(s.demand.upstream, t0)) * 3600.0 / dur
        rows.append({'t_start_s': t0, 'upstream_demand_veh_h': demand,
                     'entered_veh_h': m.entries[0, i] * 3600.0 / dur,
                     'up_flow_veh_h': m.flow_veh_h[up, i],
                     'up_speed_m_s': m.space_mean_speed[up, i],
                     'down_flow_veh_h': m.flow_veh_h[down, i],
                     'down_speed_m_s': m.space_mean_speed[down, i],
                     'entry_queue': int(m.queue[min((i + 1) * per, m.queue.shape[0] - 1), 0])})
        t0 += dur
    return rows


RUN_COLUMNS = ('case', 'engine', 'seed', 'widen_m', 'capacity_veh_h', 'breakdown_min',
               'discharge_veh_h', 'capacity_drop_pct', 'entry_max_veh_h', 'free_speed_m_s',
               'max_entry_queue', 'arrived', 'entered', 'queued', 'left', 'crashes',
               'road_exits', 'unsafe_pairs', 'vehicle_steps', 'wall_time_s')
SUMMARY_COLUMNS = ('case', 'engine', 'widen_m', 'seeds', 'capacity_veh_h',
                   'capacity_min_veh_h', 'capacity_max_veh_h', 'breakdowns',
                   'discharge_veh_h', 'discharge_min_veh_h', 'discharge_max_veh_h',
                   'capacity_drop_pct', 'entry_max_veh_h', 'crashes', 'road_exits',
                   'unsafe_pairs')


def summarise(rows: list[dict]) -> list[dict]:
    """Per (case, engine): the mean and the spread over seeds."""
    out = []
    keys = sorted({(r['engine'], r['case']) for r in rows},
                  key=lambda k: (k[0] != 'lane_free', k[0],
                                 [c.name for c in CASES].index(k[1])))
    for engine, case in keys:
        at = [r for r in rows if r['engine'] == engine and r['case'] == case]
        cap = np.array([r['capacity_veh_h'] for r in at])
        dis = np.array([r['discharge_veh_h'] for r in at])
        drop = np.array([r['capacity_drop_pct'] for r in at])
        ok = np.isfinite(dis)
        out.append({'case': case, 'engine': engine, 'widen_m': at[0]['widen_m'],
                    'seeds': len(at), 'capacity_veh_h': float(cap.mean()),
                    'capacity_min_veh_h': float(cap.min()),
                    'capacity_max_veh_h': float(cap.max()),
                    'breakdowns': int(np.isfinite([r['breakdown_min'] for r in at]).sum()),
                    'discharge_veh_h': float(dis[ok].mean()) if ok.any() else float('nan'),
                    'discharge_min_veh_h': float(dis[ok].min()) if ok.any() else float('nan'),
                    'discharge_max_veh_h': float(dis[ok].max()) if ok.any() else float('nan'),
                    'capacity_drop_pct': float(drop[ok].mean()) if ok.any() else float('nan'),
                    'entry_max_veh_h': float(max(r['entry_max_veh_h'] for r in at)),
                    'crashes': sum(r['crashes'] for r in at),
                    'road_exits': sum(r['road_exits'] for r in at),
                    'unsafe_pairs': sum(r['unsafe_pairs'] for r in at)})
    return out


def _write(path: str, rows: list[dict], columns) -> None:
    with open(path, 'w', newline='') as fh:
        w = csv.DictWriter(fh, fieldnames=list(columns), extrasaction='ignore')
        w.writeheader()
        for r in rows:
            w.writerow({k: (f'{v:.6g}' if isinstance(v, float) else v) for k, v in r.items()
                        if k in columns})


def jobs_of(seeds: list[int], models=(), minutes: float = RUN_MIN,
            lane_free: bool = True) -> list[Job]:
    """Every case lane-free (unless not ``lane_free``) and in each of SUMO's ``models``,
    per seed, and the runs of the heat map (the first seed)."""
    engines = ['lane_free'] * lane_free + [*models]
    out = []
    for engine in engines:
        for case in CASES:
            if engine != 'lane_free' and case.widen == 1.7:
                continue          # no lane: the lane network of 1.7 m more is the on-ramp's
            out += [Job(case, engine, seed, minutes) for seed in seeds]
    if lane_free:
        out.append(Job(CASES[0], 'lane_free', seeds[0], minutes, triangle=True))
    if models:
        out.append(Job(CASES[0], models[0], seeds[0], minutes, triangle=True))
    return out


def parse_args(argv: list[str] | None, prog: str, sumo: bool) -> argparse.Namespace:
    ap = argparse.ArgumentParser(
        prog=f'python -m {prog}',
        description='The bottleneck study (docs/roads.md): an on-ramp, the same widened by '
        "1.7 and 3.4 m, a lane drop and the plain road, lane-free and in SUMO's lanes, "
        'from demand ramps.')
    ap.add_argument('--seeds', type=int, nargs='+', default=[1, 2, 3],
                    help='seeds of every case on every engine (the arrivals); the heat '
                    "map's breakdown-and-recovery runs use the first [1 2 3]")
    ap.add_argument('--jobs', type=int, default=os.cpu_count() or 1,
                    help='parallel worker processes, one run each [%(default)s]')
    scheduler.add_options(ap)
    ap.add_argument('--out', default='results/bottleneck',
                    help='output folder of the tables, series and plots [%(default)s]')
    ap.add_argument('--no-sumo', action='store_true',
                    help='the lane-free runs only' if sumo else argparse.SUPPRESS)
    ap.add_argument('--sumo-only', action='store_true',
                    help="SUMO's runs only (lane-free ones kept in another folder join "
                    'them with --table-only --with)' if sumo else argparse.SUPPRESS)
    ap.add_argument('--minutes', type=float, default=RUN_MIN,
                    help='length of each run; the demand ramps over its first 2/3 '
                    '[%(default)s]')
    ap.add_argument('--table-only', action='store_true',
                    help='run nothing: redraw the tables, plots and --doc from the runs '
                    'kept in --out (runs.csv, series.csv, breakdown_runs.pkl)')
    ap.add_argument('--with', dest='also', nargs='+', default=[], metavar='DIR',
                    help='with --table-only: the runs kept in these folders too (other '
                    "seeds of the study, run on their own), in the tables and the page; "
                    "the heat map stays --out's")
    ap.add_argument('--doc', default=None, metavar='PATH',
                    help="also write the study's page there (the tables, the plots copied "
                    'beside it, stamped with the command, machine and date)')
    args = ap.parse_args(argv)
    if args.jobs < 1:
        ap.error(f'--jobs={args.jobs} is invalid: accepted range is an integer >= 1')
    if args.also and not args.table_only:
        ap.error('--with needs --table-only')
    if args.no_sumo and args.sumo_only:
        ap.error('--no-sumo and --sumo-only leave nothing to run')
    args.backend = scheduler.backend_of(args, ap)
    return args


def study(argv: list[str] | None, prog: str, lanes_job=None, models=SUMO_MODELS,
          sumo_version: str | None = None) -> int:
    """The study's command line (``python -m tf_core.baseline.bottleneck``, which passes
    ``lanes_job``, the task of a SUMO model's job,
    :func:`tf_core.baseline.bottleneck.run_sumo_job`; without it the lane-free runs
    only)."""
    args = parse_args(argv, prog, lanes_job is not None)
    command = pages.command_line(prog, argv)
    folders = [args.out, *args.also]
    if args.table_only:
        runs, series, breakdowns = [], [], None
        try:
            for k, folder in enumerate(folders):
                r, ser, heat = read_outputs(folder)
                runs, series = runs + r, series + ser
                breakdowns = heat if k == 0 else breakdowns
            with open(os.path.join(args.out, 'study.json')) as fh:
                meta = json.load(fh)
        except FileNotFoundError as err:
            print(f'{prog}: error: no {err.filename}; run without --table-only',
                  file=sys.stderr)
            return 1
        draw(runs, series, breakdowns, args.out, road_report.stamp(meta['command']))
    else:
        runs = run_study(args, command, lanes_job, models, sumo_version)
    if args.doc:
        write_doc(args.doc, command, folders, runs)
        print(f'wrote {args.doc}')
    return 0


def _line(job: Job, r: dict) -> str:
    return (f'{r["engine"]} {r["case"]} seed {r["seed"]}'
            f'{" (breakdown and recovery)" if job.triangle else ""}: capacity '
            f'{r["capacity_veh_h"]:.0f} veh/h, breakdown {r["breakdown_min"]:.0f} min, '
            f'discharge {r["discharge_veh_h"]:.0f}, entry {r["entry_max_veh_h"]:.0f}, '
            f'crashes {r["crashes"]} ({r["wall_time_s"]:.0f} s)')


def run_study(args: argparse.Namespace, command: str, lanes_job, models,
              sumo_version: str | None) -> list[dict]:
    """Every run of the study, on ``args.backend`` (a task per job: :func:`run_job`, or
    ``lanes_job`` for SUMO's; the journal ``args.out/runs/``, from which a study resumes);
    their outputs in ``args.out``; the runs' rows."""
    sumo = lanes_job is not None and not args.no_sumo
    os.makedirs(args.out, exist_ok=True)
    start = time.perf_counter()
    load = os.getloadavg()[0]
    if not sumo and getattr(args, 'sumo_only', False):
        raise SystemExit('--sumo-only needs SUMO (python -m tf_core.baseline.bottleneck)')
    jobs = jobs_of(args.seeds, models if sumo else (), args.minutes,
                   lane_free=not args.sumo_only)
    print(f'[bottleneck] {len(jobs)} runs on {args.backend.describe()}', flush=True)
    index = {job: k for k, job in enumerate(jobs)}
    results: list[dict | None] = [None] * len(jobs)

    def finished(job: Job, result: dict) -> str:
        results[index[job]] = result
        return _line(job, result)

    journal = scheduler.Journal(os.path.join(args.out, 'runs'))
    # libsumo runs one simulation per process
    with scheduler.Runner(args.backend, 'bottleneck', exclusive=sumo) as runner:
        # the longest first, so that the workers end together
        for job in sorted(jobs, key=lambda j: j.engine != 'lane_free'):
            runner.submit(run_job if job.engine == 'lane_free' else lanes_job, job,
                          finished, journal)
        runner.run()
    for r, job in zip(results, jobs):
        if job.triangle:
            r['measure'] = RoadMeasure.from_plain(r['measure'])
            r['scenario'] = job_scenario(job)
    wall = time.perf_counter() - start
    meta = {'command': command, 'wall_time_s': wall,
            'load_average_start': load, 'load_average_end': os.getloadavg()[0],
            'cores': os.cpu_count(), 'jobs': args.jobs,
            'backend': args.backend.describe(), 'seeds': args.seeds,
            'minutes': args.minutes, 'sumo': sumo_version if sumo else None}
    write_outputs(results, jobs, args.out, meta)
    pages.record(args.out, command, wall)
    print(f'[bottleneck] {len(jobs)} runs in {wall:.0f} s; {args.out}/bottleneck.md')
    return [r for r, j in zip(results, jobs) if not j.triangle]


BREAKDOWN_RUNS = 'breakdown_runs.pkl'


def write_outputs(results: list[dict], jobs: list[Job], out: str, meta: dict) -> None:
    """runs.csv, summary.csv, series.csv, the heat map's runs (``BREAKDOWN_RUNS``), the
    plots, bottleneck.md and study.json."""
    runs = [r for r, j in zip(results, jobs) if not j.triangle]
    _write(os.path.join(out, 'runs.csv'), runs, RUN_COLUMNS)
    series = [{'case': r['case'], 'engine': r['engine'], 'seed': r['seed'],
               'run': 'triangle' if j.triangle else 'ramp', **row}
              for r, j in zip(results, jobs) for row in r['series']]
    _write(os.path.join(out, 'series.csv'), series, list(series[0]))
    breakdowns = [{k: r[k] for k in ('engine', 'case', 'seed', 'measure', 'scenario')}
                  for r, j in zip(results, jobs) if j.triangle]
    with open(os.path.join(out, BREAKDOWN_RUNS), 'wb') as fh:
        pickle.dump(breakdowns, fh)
    with open(os.path.join(out, 'study.json'), 'w') as fh:
        json.dump(meta, fh, indent=1)
    draw(runs, series, breakdowns, out, road_report.stamp(meta['command']))


def draw(runs: list[dict], series: list[dict], breakdowns: list[dict] | None, out: str,
         caption: str) -> None:
    """summary.csv, bottleneck.md, series.png and (from the heat map's runs, where kept)
    heatmap_breakdown.png, from the runs' rows and series."""
    summary = summarise(runs)
    _write(os.path.join(out, 'summary.csv'), summary, SUMMARY_COLUMNS)
    _plot_series(runs, series, os.path.join(out, 'series.png'), caption)
    if breakdowns:
        _plot_heatmaps(breakdowns, os.path.join(out, 'heatmap_breakdown.png'), caption)
    with open(os.path.join(out, 'bottleneck.md'), 'w') as fh:
        fh.write(report(summary, runs))


def read_outputs(out: str) -> tuple[list[dict], list[dict], list[dict] | None]:
    """The runs' rows (runs.csv), the series (series.csv) and the heat map's runs (None
    where not kept) of a study in ``out``."""
    def num(v: str):
        for kind in (int, float):
            try:
                return kind(v)
            except ValueError:
                pass
        return v

    def rows(name: str) -> list[dict]:
        with open(os.path.join(out, name), newline='') as fh:
            return [{k: (v if k in ('case', 'engine', 'run') else num(v))
                     for k, v in r.items()} for r in csv.DictReader(fh)]

    runs, series = rows('runs.csv'), rows('series.csv')
    for r in runs:
        r['widen_m'] = float(r['widen_m'])
    breakdowns = None
    path = os.path.join(out, BREAKDOWN_RUNS)
    if os.path.isfile(path):
        with open(path, 'rb') as fh:
            breakdowns = pickle.load(fh)
    return runs, series, breakdowns


def per_metre(summary: list[dict]) -> list[dict]:
    """Per engine: each widening's capacity gain over the plain on-ramp, and per metre."""
    out = []
    for engine in sorted({r['engine'] for r in summary}):
        at = {r['case']: r for r in summary if r['engine'] == engine}
        if 'onramp' not in at:
            continue
        base = at['onramp']['capacity_veh_h']
        for case in ('onramp_widened_1.7', 'onramp_widened_3.4'):
            if case in at:
                gain = at[case]['capacity_veh_h'] - base
                out.append({'engine': engine, 'case': case, 'widen_m': at[case]['widen_m'],
                            'gain_veh_h': gain, 'per_m_veh_h': gain / at[case]['widen_m']})
    return out


def report(summary: list[dict], runs: list[dict]) -> str:
    """bottleneck.md: the summary, the gain per metre of widening, the runs."""
    def f(v, fmt='{:.0f}'):
        return '·' if not np.isfinite(v) else fmt.format(v)

    lines = ['# Bottleneck study', '',
             '| engine | case | capacity (veh/h), mean (min-max) | breakdowns | '
             'discharge (veh/h) | capacity drop | entry max (veh/h) | crashes / exits / '
             'unsafe |', '|---|---|---|---|---|---|---|---|']
    for r in summary:
        lines.append(f'| {r["engine"]} | {r["case"]} | {f(r["capacity_veh_h"])} '
                     f'({f(r["capacity_min_veh_h"])}-{f(r["capacity_max_veh_h"])}) | '
                     f'{r["breakdowns"]}/{r["seeds"]} | {f(r["discharge_veh_h"])} | '
                     f'{f(r["capacity_drop_pct"], "{:.1f} %")} | {f(r["entry_max_veh_h"])} | '
                     f'{r["crashes"]} / {r["road_exits"]} / {r["unsafe_pairs"]} |')
    lines += ['', '| engine | widening | capacity gain over the on-ramp (veh/h) | per metre |',
              '|---|---|---|---|']
    for r in per_metre(summary):
        lines.append(f'| {r["engine"]} | {r["widen_m"]} m | {r["gain_veh_h"]:+.0f} | '
                     f'{r["per_m_veh_h"]:+.0f} |')
    lines += ['', '## Runs', '', '| ' + ' | '.join(RUN_COLUMNS[:10]) + ' |',
              '|' + '---|' * 10]
    for r in runs:
        lines.append('| ' + ' | '.join(f(r[c], '{:.4g}') if isinstance(r[c], float)
                                       else str(r[c]) for c in RUN_COLUMNS[:10]) + ' |')
    return '\n'.join(lines) + '\n'


TITLE = 'Open roads: an on-ramp, local widening and a lane drop'
INTRO = """\
Every other page is a ring with a fixed number of vehicles. This one is an open motorway
(issue 19): a demand enters upstream, vehicles leave downstream, and a bottleneck in
between (an on-ramp, the same with the road widened around its merge, a lane drop) sets
what gets through. The paper (Papageorgiou et al., "Lane-free Artificial-Fluid Concept for
Vehicular Traffic") claims that "limited road widening around problematic bottleneck areas
(e.g. on-ramps ...) may be sufficient to dissolve local capacity problems" and
"incremental capacity increases, as a result of incremental road widening, in contrast to
the need to widen conventional roads by lane quanta". The study below measures both, in
TrafficFluid and in SUMO's lanes on the same roads.

## The open road

**The road as data** (`Road` in `tf_core/params.py`, kind `open`; `tf_core/road/profile.py`).
A straight road of length L with a right edge r(x) and a left edge l(x), both piecewise
linear; the width is W(x) = l(x) - r(x) and y = 0 is the right edge of the main
carriageway. The width profile (`Road.profile`, [x, W] points) is the left edge: a lane
drop lowers it (10.2 -> 6.8 m over a 150 m taper at x = 2000 m), a widening raises it
(by 1.7 or 3.4 m over [2000, 2400] m, with 100 m tapers either side). An on-ramp
(`Road.on_ramps`) is a merge zone on the right: r = -3.4 m over [x0, x1] = [2000, 2300] m,
back to 0 over a 50 m taper; its vehicles enter at the ramp's end (the zone's start, on
the ramp's centre line, at most at the ramp's 25 m/s) and merge with the strategy's forces
and nudging. The ring is the road whose profile is empty (constant edges), bit for bit as
before. The presets `motorway_onramp`, `motorway_onramp_widened` (1.7 m) and
`motorway_lanedrop` (`presets/scenarios.yaml`) are 4 km of 10.2 m with the bottleneck at
2 km, each with a default demand.

**The engine** (`tf_core/sim/open_road.py`) keeps the vehicles on [0, L] of a ring 4 L
long whose rest stays empty, so that the ring's machinery (the order, the compiled
strategy, passing and filter, the kinematics of 4.G) serves unchanged; each step the
commands, the kinematics, the exits at x = L, the arrivals and entries, then the exact
safety measurement (overlaps, vehicles off the road, unsafe pairs) and the conservation
check (arrived = left + on the road + queued).

**The boundaries** (`tf_core/sim/boundaries.py`). Upstream and at each on-ramp a demand
profile (veh/h over time: constant, steps, linear ramps) draws seeded Poisson arrivals
with the class mix and desired speeds of 4.G into a point queue. A queued vehicle enters
only where the safety filter's invariant holds with it placed (every pair it forms safe,
and it can stop inside, or before the end of, the road it will meet), keeping the aura's
time gap to the vehicle ahead in its band, at the fastest such lateral place, and only at
a free-flow speed (at least the slowest desired speed, 25 m/s): a vehicle that could only
enter at a crawl waits. **The entry must not be the bottleneck**: an entry caps what it
admits, so the road is fed over 2 km of plain road before the bottleneck, and each run
measures the entry's own limit (the largest 5-minute rate of upstream entries); the plain
road (no bottleneck) shows the limit alone where the demand exceeds it (lane-free: a
demand of up to 20000 veh/h, above the limit in the table below). In SUMO the
upstream vehicles depart anywhere free on the first kilometre (`feed='random_free'` in
`tf_core/baseline/roads.py`), since SUMO's insertion at a point caps three lanes well
below what they carry.

**The filter on a varying width** is in
[safety.md, "A road whose width varies"](safety.md#a-road-whose-width-varies): the road
condition over the stopping stretch, a wall at the nearest edge ahead or a stop before
the point where a narrowing would leave the vehicle off the road (Lemma 5), and vehicles
entering and leaving; the strategy's eq. (10) and passing's candidates look at the edges
ahead. Crash-free by construction, and counted independently below.

**The measurement** (`tf_core/sim/road_measure.py`, `tf_core/studies/road_report.py`):
detectors every 250 m (flow, time- and space-mean speed, density per 60 s), Edie's
figures on 100 m x 60 s cells (the heat map), the cumulative counts and the queue of each
boundary, as CSV and plots.

**SUMO's roads** (`tf_core/baseline/roads.py`): 3.4 m lanes, as many as the width holds
(halves rounded down: the lane drop ends a lane at its taper's midpoint, the 3.4 m
widening adds a fourth lane, the 1.7 m widening adds none, so SUMO has no such case), an
acceleration lane at the on-ramp, our arrivals as SUMO's vehicles, our detectors on its
trajectories; Krauss with tau 1.0 s (SUMO's default) and 0.65 s (the strongest
lane-based model of [baseline.md](baseline.md)).

## Running it

```bash
python -m tf_core.run --scenario motorway_onramp --out results/onramp   # one run, plots
python -m tf_core.run --scenario motorway_lanedrop --upstream 0:6000,1800:14000 \\
    --out results/lanedrop
make bottleneck      # the study below: results/bottleneck/ and this page
python -m tf_core.baseline.bottleneck --out results/bottleneck --table-only --doc docs/roads.md
```

`python -m tf_core.run --help` names the demand options; the study's own options are in
`python -m tf_core.baseline.bottleneck --help` (`--no-sumo`, or
`python -m tf_core.studies.bottleneck`, runs the lane-free cases alone).

## The bottleneck study

Each case is 4 km of 10.2 m (`authors2019+passing`, the filter on) with the bottleneck at
2 km: the on-ramp (2000 veh/h on the ramp), the same widened by 1.7 m and by 3.4 m over
[2000, 2400] m, the lane drop to 6.8 m, and the plain road. The upstream demand rises
linearly over the first 40 minutes of a 60-minute run (lane-free 6000 -> 20000 veh/h,
SUMO's lanes 2000 -> 9000) and then holds. Detectors at 1750 m (upstream) and 3000 m
(downstream), 60 s intervals:

- *breakdown*: the first interval from which the speed upstream stays below 70 % of its
  free-flow speed (the median of the first 10 minutes) for 5 intervals;
- *capacity*: the largest 5-minute downstream flow ending before breakdown; in a run
  without breakdown the largest of the run (the road carried all that entered: a lower
  bound, which the entry's limit then caps);
- *queue discharge*: the mean downstream flow from 5 minutes after breakdown on, over the
  intervals in which the upstream detector is congested (capacity drop: 1 - discharge /
  capacity);
- *entry limit*: the largest 5-minute rate of upstream entries of the case's runs (the
  plain road's is the entry's own; where a queue spilled back to the entry before the
  demand reached that, it is lower: the queue, not the entry, held the inflow).

The heat map is one run of the on-ramp whose demand rises to a peak (lane-free 17000
veh/h, SUMO's 7500) over the first 24 minutes, falls back over the next 24 and then holds:
a breakdown and its recovery.

The first figure shows each case's run of the first seed: the flow at 3000 m per 60 s
against the upstream demand (above) and the speed at 1750 m (below); the second, the heat
map (Edie's speed on 100 m x 60 s cells) of the breakdown-and-recovery runs, lane-free and
in SUMO's lanes (Krauss, tau 1.0 s)."""


def _fmt(v: float, fmt: str = '{:.0f}') -> str:
    return '-' if not np.isfinite(v) else fmt.format(v)


def page_body(runs: list[dict], metas: list[dict], folders: list[str]) -> str:
    """The page's results: the capacities beside the entry's limit, discharge, crashes,
    the gain per metre of widening, and the paper's claim judged from them."""
    summary = summarise(runs)
    at = {(r['engine'], r['case']): r for r in summary}
    engines = sorted({r['engine'] for r in runs}, key=lambda e: e != 'lane_free')
    seeds = {e: sorted({r['seed'] for r in runs if r['engine'] == e}) for e in engines}
    named = {', '.join(map(str, s)) for s in seeds.values()}
    said = named.pop() if len(named) == 1 else '; '.join(
        f'{", ".join(map(str, s))} ({e})' for e, s in seeds.items())
    held = {(r['engine'], r['case']): 0 for r in summary}
    for r in runs:
        if not np.isfinite(r['breakdown_min']):
            held[r['engine'], r['case']] += 1
    lines = [f'Seeds {said}; mean (min-max over seeds) in veh/h. '
             '"no breakdown" counts the runs whose capacity is the largest flow of the run '
             '(a lower bound). Crashes are overlaps of two vehicles; exits, vehicles off the '
             'road; unsafe, pairs neither longitudinally nor laterally safe (lane-free '
             'only; SUMO counts its collisions).', '',
             '| engine | case | capacity | no breakdown | entry limit | queue discharge | '
             'capacity drop | largest entry queue | crashes / exits / unsafe |',
             '|---|---|---|---|---|---|---|---|---|']
    for r in summary:
        key = (r['engine'], r['case'])
        queue = max(x['max_entry_queue'] for x in runs if (x['engine'], x['case']) == key)
        lines.append(
            f'| {r["engine"]} | {r["case"]} | **{_fmt(r["capacity_veh_h"])}** '
            f'({_fmt(r["capacity_min_veh_h"])}-{_fmt(r["capacity_max_veh_h"])}) | '
            f'{held[key]}/{r["seeds"]} | {_fmt(r["entry_max_veh_h"])} | '
            f'{_fmt(r["discharge_veh_h"])} | {_fmt(r["capacity_drop_pct"], "{:.1f} %")} | '
            f'{queue} | {r["crashes"]} / {r["road_exits"]} / {r["unsafe_pairs"]} |')
    free = [r for r in runs if r['engine'] == 'lane_free']
    steps = sum(r['vehicle_steps'] for r in free)
    bad = sum(r['crashes'] + r['road_exits'] + r['unsafe_pairs'] for r in free)
    lines += ['', f'Lane-free: {steps:,} vehicle-steps in all, {bad} '
              'crash, road-exit or unsafe-pair events.', '',
              '### Widening, per metre', '',
              '| engine | widening | capacity gain over the on-ramp (veh/h) | per metre | '
              'on-ramp spread (max - min) |', '|---|---|---|---|---|']
    for r in per_metre(summary):
        base = at[r['engine'], 'onramp']
        spread = (f'{base["capacity_max_veh_h"] - base["capacity_min_veh_h"]:.0f}'
                  if base['seeds'] > 1 else '- (one seed)')
        lines.append(f'| {r["engine"]} | {r["widen_m"]:g} m | {r["gain_veh_h"]:+.0f} | '
                     f'{r["per_m_veh_h"]:+.0f} | {spread} |')
    lines += ['', '### The claim judged', '', *judge(summary, held, runs)]
    walls = [m.get('wall_time_s') for m in metas]
    if None not in walls:
        meta = metas[0]
        per_run = ', '.join(
            f'{e} {np.mean([r["wall_time_s"] for r in runs if r["engine"] == e]):.0f}'
            for e in sorted({r['engine'] for r in runs}, key=lambda e: e != 'lane_free'))
        lines += ['', f'The study: {len(runs)} runs of {meta.get("minutes", RUN_MIN):g} '
                  f"minutes (and the heat map's runs) in {sum(walls) / 60.0:.0f} min wall"
                  + (f' ({len(metas)} commands, one after another)' if len(metas) > 1
                     else '')
                  + f', {meta.get("backend") or str(meta.get("jobs")) + " worker(s)"}, '
                  f'SUMO {meta.get("sumo") or "not run"}; '
                  f'per run (s): {per_run}.']
    if any(s != [1, 2, 3] for s in seeds.values()):
        lines += ['', f'`make bottleneck` runs seeds 1, 2, 3; the figures here are of seeds '
                  f'{said} only.']
    lines += ['', 'Every run, its series and the tables: '
              + ', '.join(f'`{f}/`' for f in folders)
              + ' (`runs.csv`, `series.csv`, `summary.csv`, `bottleneck.md`).']
    return '\n'.join(lines) + '\n'


def judge(summary: list[dict], held: dict, runs: list[dict] = ()) -> list[str]:
    """The paper's widening claim, sentence by sentence from the numbers."""
    at = {(r['engine'], r['case']): r for r in summary}
    out = []
    lf = 'lane_free'
    if (lf, 'onramp') not in at:
        return ['The lane-free on-ramp was not run.']
    base = at[lf, 'onramp']
    spread = base['capacity_max_veh_h'] - base['capacity_min_veh_h']
    gains = [(r['engine'], r['widen_m'], r['gain_veh_h']) for r in per_metre(summary)]
    spreads = {e: at[e, 'onramp']['capacity_max_veh_h'] - at[e, 'onramp']['capacity_min_veh_h']
               for e, c in at if c == 'onramp'}
    helped = [g for g in gains if g[2] > spreads[g[0]]]
    dissolved = [c for e, c in at if c.startswith('onramp_widened')
                 and at[e, c]['breakdowns'] == 0]
    out.append('In these runs a widening over the merge zone ' + (
        'raised the capacity in ' + ', '.join(f'{e} {w:g} m ({g:+.0f})' for e, w, g in helped)
        if helped else 'raised no capacity: ' + ', '.join(
            f'{e} {w:g} m {g:+.0f} veh/h' for e, w, g in gains)) + '; ' + (
        'no widened case was free of breakdown.' if not dissolved else
        f'{len(dissolved)} widened case(s) kept free of breakdown.'))
    out.append('')
    for case in ('onramp_widened_1.7', 'onramp_widened_3.4'):
        if (lf, case) not in at:
            continue
        w = at[lf, case]
        gain = w['capacity_veh_h'] - base['capacity_veh_h']
        if base['seeds'] < 2:
            size = 'one seed: no spread measured'
        else:
            size = ('within' if abs(gain) <= spread else 'beyond') + (
                f' the on-ramp\'s spread over seeds, {spread:.0f}')
        broke = w['breakdowns']
        out.append(
            f'- *Lane-free, widened by {w["widen_m"]:g} m*: capacity {w["capacity_veh_h"]:.0f} '
            f'against the on-ramp\'s {base["capacity_veh_h"]:.0f} veh/h, {gain:+.0f} '
            f'({gain / w["widen_m"]:+.0f} per metre; {size}); it broke down in '
            f'{broke} of {w["seeds"]} runs (the on-ramp in {base["breakdowns"]} of '
            f'{base["seeds"]}). ' + (
                'The bottleneck is not dissolved.' if broke else
                'No breakdown: the widened merge carried all that entered, up to the entry\'s '
                f'limit ({w["entry_max_veh_h"]:.0f}).'))
    if any(at[lf, c]['capacity_veh_h'] < base['capacity_veh_h']
           for c in ('onramp_widened_1.7', 'onramp_widened_3.4') if (lf, c) in at):
        out.append('- *Where a widening lowers the capacity*: the widened width ends 50 m '
                   "after the merge zone's taper (2350 m), so the widening's own narrowing, "
                   "back to 10.2 m over [2400, 2500] m, is met in the merge's traffic; the "
                   'study has no case that widens the plain road or ends the widening '
                   'farther downstream, so it does not separate the two.')
    for engine in sorted({e for e, _ in at if e != lf}):
        if (engine, 'onramp') not in at or (engine, 'onramp_widened_3.4') not in at:
            continue
        b, w = at[engine, 'onramp'], at[engine, 'onramp_widened_3.4']
        gain = w['capacity_veh_h'] - b['capacity_veh_h']
        out.append(f'- *{engine}, a fourth lane over the merge (3.4 m)*: capacity '
                   f'{w["capacity_veh_h"]:.0f} against {b["capacity_veh_h"]:.0f} veh/h, '
                   f'{gain:+.0f} ({gain / 3.4:+.0f} per metre); broke down in '
                   f'{w["breakdowns"]} of {w["seeds"]} runs (the on-ramp in '
                   f'{b["breakdowns"]} of {b["seeds"]}). 1.7 m buys SUMO no lane and nothing.')
    if (lf, 'plain') in at:
        p = at[lf, 'plain']
        out.append(f'- *The entry*: the plain lane-free road carried {p["capacity_veh_h"]:.0f} '
                   f'veh/h with the entry at {p["entry_max_veh_h"]:.0f} (broke down in '
                   f'{p["breakdowns"]} of {p["seeds"]}; the demand peaks at '
                   f'{LANE_FREE_DEMAND[1]:.0f}); a lane-free capacity near that figure in a run '
                   "without breakdown is the entry's, not the bottleneck's.")
    for engine in sorted({e for e, _ in at if e != lf}):
        if (engine, 'plain') in at:
            p = at[engine, 'plain']
            queue = max([r['max_entry_queue'] for r in runs
                         if (r['engine'], r['case']) == (engine, 'plain')], default=0)
            if p['entry_max_veh_h'] < 0.95 * SUMO_DEMAND[1]:
                said = "below the demand, so the entry's own limit."
            elif queue > 100:
                said = (f'near the demand, with up to {queue} vehicles queued at the entry: '
                        "at or near the entry's limit, not separated from the demand.")
            else:
                said = "the demand itself; the entry's limit lies above it, unmeasured."
            out.append(f'- *{engine}, the plain road*: {p["capacity_veh_h"]:.0f} veh/h, the '
                       f'entry at {p["entry_max_veh_h"]:.0f} against a demand peaking at '
                       f'{SUMO_DEMAND[1]:.0f}: {said}')
    if (lf, 'lanedrop') in at:
        d = at[lf, 'lanedrop']
        out.append(f'- *The lane drop* (10.2 -> 6.8 m): lane-free {d["capacity_veh_h"]:.0f} '
                   f'veh/h, discharge {_fmt(d["discharge_veh_h"])}; ' + '; '.join(
                       f'{e} {at[e, "lanedrop"]["capacity_veh_h"]:.0f}, discharge '
                       f'{_fmt(at[e, "lanedrop"]["discharge_veh_h"])}'
                       for e in sorted({e for e, _ in at if e != lf})
                       if (e, 'lanedrop') in at) + '.')
    early = [f'{e} {c} ({at[e, c]["capacity_veh_h"]:.0f} before breakdown, '
             f'{at[e, c]["discharge_veh_h"]:.0f} after)' for e, c in at
             if at[e, c]['discharge_veh_h'] > at[e, c]['capacity_veh_h']]
    if early:
        out.append('- *Residuals*: where the queue discharge exceeds the capacity (a negative '
                   'drop), the breakdown came before the downstream flow had reached what '
                   'the bottleneck carries, and the capacity before it is an underestimate; '
                   'the discharge is the better figure there: ' + '; '.join(early) + '.')
    return out


def write_doc(path: str, command: str, folders: list[str], runs: list[dict]) -> None:
    """The study's page (docs/roads.md) from the runs of ``folders`` (the first the one
    whose plots it shows): the road, how to run it, the figures and tables."""
    metas = []
    for folder in folders:
        with open(os.path.join(folder, 'study.json')) as fh:
            metas.append(json.load(fh))
    out = folders[0]
    figures = [(os.path.join(out, 'series.png'), 'roads_series.png')]
    heat = os.path.join(out, 'heatmap_breakdown.png')
    if os.path.isfile(heat):
        figures.append((heat, 'roads_breakdown.png'))
    pages.write_page(path, TITLE, command, INTRO, figures, page_body(runs, metas, folders),
                     folders)


def _plot_series(runs: list[dict], series: list[dict], path: str, caption: str) -> None:
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    engines = sorted({r['engine'] for r in runs}, key=lambda e: e != 'lane_free')
    fig, axes = plt.subplots(2, len(engines), figsize=(5.5 * len(engines), 7.0), dpi=110,
                             squeeze=False)
    colours = dict(zip([c.name for c in CASES], plt.get_cmap('tab10').colors))
    seed = min(x['seed'] for x in runs)
    for col, engine in enumerate(engines):
        for r in runs:
            if r['engine'] != engine or r['seed'] != seed:
                continue
            rows = [row for row in series if row['run'] == 'ramp' and row['seed'] == seed
                    and row['engine'] == engine and row['case'] == r['case']]
            t = np.array([row['t_start_s'] for row in rows]) / 60.0
            axes[0, col].plot(t, [row['down_flow_veh_h'] for row in rows],
                              color=colours[r['case']], lw=1.0, label=r['case'])
            axes[1, col].plot(t, [row['up_speed_m_s'] for row in rows],
                              color=colours[r['case']], lw=1.0)
        demand = [row['upstream_demand_veh_h'] for row in rows]
        axes[0, col].plot(t, demand, color='k', ls=':', lw=1.0, label='upstream demand')
        axes[0, col].set_title(f'{engine}: flow at {DOWNSTREAM_X:g} m (60 s)')
        axes[1, col].set_title(f'speed at {UPSTREAM_X:g} m')
        axes[1, col].set_xlabel('time (min)')
        axes[0, col].set_ylabel('veh/h')
        axes[1, col].set_ylabel('m/s')
        axes[0, col].legend(fontsize=7)
    fig.text(0.01, 0.005, caption, fontsize=6.5, color='0.35')
    fig.tight_layout(rect=(0, 0.02, 1, 1))
    fig.savefig(path)
    plt.close(fig)


def _plot_heatmaps(runs: list[dict], path: str, caption: str) -> None:
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(1, len(runs), figsize=(6.5 * len(runs), 5.0), dpi=110,
                             squeeze=False)
    mesh = None
    for ax, r in zip(axes[0], runs):
        road_report.heatmap(_AsResult(r['measure']), r['scenario'], path, caption, ax=ax)
        ax.set_title(f'{r["engine"]}, {r["case"]}: speed (km/h)')
        mesh = ax.collections[0]
    fig.colorbar(mesh, ax=axes[0].tolist(), label='speed (km/h)')
    fig.text(0.01, 0.005, caption, fontsize=6.5, color='0.35')
    fig.savefig(path)
    plt.close(fig)


@dataclass(frozen=True)
class _AsResult:
    """A measurement where :func:`road_report.heatmap` wants a run."""

    measure: object


if __name__ == '__main__':
    sys.exit(study(None, 'tf_core.studies.bottleneck'))
