"""The experiment of Section 4.G: four fundamental diagrams, in one command.

For every scenario of a preset family it runs the n grid (50..450 step 50), extends it by
50 while flow has not returned to ~0 (<= ``--jam-fraction`` of the capacity) and the
vehicles still fit, adds one point 25 vehicles below the first jammed n to sharpen the
maximum density, and repeats each point for every seed. Points run in parallel, on local
processes (``--jobs``, default: all cores) or on Dask (``--scheduler``, ``--dask-workers``:
:mod:`tf_core.studies.scheduler`), and a sweep resumes from the runs of its journal
(``OUT/runs/``). It writes ``fd.csv``, ``fd_summary.csv`` (with the
published FD's capacity, critical and maximum density beside ours), ``fd_vs_published.csv``
(the flow difference at each density) and ``fd.png`` (the published points as reference
markers) into ``--out``.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from dataclasses import dataclass

from ..params import (SAFETY_MODES, Incident, Obstacle, ParameterError, Radio, Road,
                     family_names, lane_drop, load_scenario, scenario_names)
from ..radio.options import radio_of, radio_options
from ..reference import published_fd
from ..sim.engine import run
from ..model.kernel import HUMAN
from ..sim import humans, kinds
from ..sim.options import incident_options, incidents_of, traffic_options
from ..sim.placement import initial_state
from . import engines, pages, scheduler
from .fd_table import FD_COLUMNS, SUMMARY_COLUMNS, VERSUS_COLUMNS, read_rows, write_csv

# Densities whose mean flow is within this fraction of the capacity form the FD's plateau
# (the critical density alone is noisy on a flat top).
PLATEAU_FRACTION = 0.95
# A flow at or below this fraction of the capacity counts as "back to ~0" (--jam-fraction).
JAM_FRACTION = 0.02

# The n grid of the authors' families: the paper's 50..450 plus the published 425 and 475.
AUTHORS_GRID = (50, 100, 150, 200, 250, 300, 350, 400, 425, 450, 475)

SAFETY_LABELS = {'none': 'no safety layer', 'layer': 'with safety layer',
                 'filter': 'with safety filter'}


@dataclass(frozen=True)
class Point:
    """One simulation of the sweep."""

    scenario: str
    family: str
    safety: str
    n: int
    seed: int
    steps: int
    window: int
    engine: str = 'batch'
    radio: Radio = Radio()
    incidents: tuple[Incident, ...] = ()
    obstacles: tuple[Obstacle, ...] = ()
    cav_share: float = 1.0
    truck_share: float = 0.0
    emergency: int = 0


# The columns a sweep on an imperfect radio adds to fd.csv.
RADIO_COLUMNS = ('radio', 'fallbacks', 'blind_pairs')
# The column a sweep with incidents or obstacles adds to fd.csv.
INCIDENT_COLUMNS = ('incidents',)
# The columns a sweep of mixed traffic (--cav-share below 1, --truck-share or --emergency
# above 0) adds to fd.csv.
MIXED_COLUMNS = ('cav_share', 'truck_share', 'emergency', 'humans', 'crashes_by_cav',
                 'crashes_by_human', 'emergency_speed_m_s', 'cav_speed_m_s')


def incident_label(incidents: tuple[Incident, ...], obstacles: tuple[Obstacle, ...],
                   road: Road) -> str:
    """The incidents in the command lines' words, e.g. '500:0 500:3,7 lane-drop' ('none')."""
    parts = [f'{i.step}:{",".join(map(str, i.vehicles))}' for i in incidents]
    parts += ['lane-drop' if ob == lane_drop(road) else
              f'obstacle {ob.length:g}x{ob.width:g} m at x={ob.x:g} y={ob.y:g}'
              for ob in obstacles]
    return ' '.join(parts) or 'none'


def radio_label(radio: Radio) -> str:
    """The radio in words, e.g. 'loss 0.3, latency 1, range 100 m' ('perfect')."""
    parts = []
    if radio.loss:
        model = '' if radio.loss_model == 'bernoulli' else f' (bursts of {radio.burst:g})'
        parts.append(f'loss {radio.loss:g}{model}')
    if radio.latency:
        parts.append(f'latency {radio.latency}')
    if radio.range_m is not None:
        parts.append(f'range {radio.range_m:g} m')
    if radio.hold is not None:
        parts.append(f'hold {radio.hold}')
    return ', '.join(parts) or 'perfect'


def run_point(p: Point) -> dict:
    """Simulate one point with the chosen engine; returns its CSV row."""
    if p.engine != engines.BATCH:
        return engines.load(p.engine)(p)
    scenario = load_scenario(p.scenario, p.family,
                             strategy={'safety': p.safety},
                             measurement={'steps': p.steps, 'window': p.window},
                             radio=vars(p.radio), incidents=p.incidents,
                             obstacles=p.obstacles,
                             traffic={'cav_share': p.cav_share, 'truck_share': p.truck_share,
                                      'emergency': p.emergency})
    r = run(scenario, p.n, p.seed)
    return {'radio': radio_label(p.radio), 'fallbacks': r.fallbacks,
            'blind_pairs': r.blind_pairs, 'cav_share': p.cav_share,
            'truck_share': p.truck_share, 'emergency': p.emergency, 'humans': r.humans,
            'emergency_speed_m_s': r.emergency_speed_m_s, 'cav_speed_m_s': r.cav_speed_m_s,
            'crashes_by_cav': r.crashes_by_cav, 'crashes_by_human': r.crashes_by_human,
            'incidents': incident_label(p.incidents, p.obstacles, scenario.road),
            'scenario': p.scenario, 'family': p.family, 'safety': p.safety,
            'engine': 'batch', 'n': p.n, 'seed': p.seed, 'steps': p.steps,
            'density_veh_km': r.density_veh_km, 'flow_veh_h': r.flow_veh_h,
            'space_mean_flow_veh_h': r.space_mean_flow_veh_h,
            'mean_speed_m_s': r.mean_speed_m_s, 'detector_crossings': r.detector_crossings,
            'crashes': r.crashes, 'road_exits': r.road_exits,
            'filter_changed_share': r.filter_changed_share,
            'unsafe_pairs': r.unsafe_pairs,
            'wall_time_s': round(r.wall_time_s, 3)}


def fits(scenario: str, family: str, n: int, seed: int,
         obstacles: tuple[Obstacle, ...] = (), cav_share: float = 1.0,
         truck_share: float = 0.0, emergency: int = 0) -> bool:
    """Whether n vehicles can be placed on the scenario's road at t = 0 (seed's draw),
    around the obstacles, with the trucks of ``truck_share``, the human drivers of
    ``cav_share`` on their lanes and ``emergency`` emergency vehicles among the CAV cars."""
    try:
        s = load_scenario(scenario, family, obstacles=obstacles,
                          traffic={'cav_share': cav_share, 'truck_share': truck_share,
                                   'emergency': emergency})
        state = initial_state(s, n, seed)
        if s.traffic.mixed:
            humans.on_lanes(state, kinds.kinds(s, n, seed) == HUMAN, s)
    except ParameterError:
        return False
    return True


def peak_and_jam(flows: dict, jam_fraction: float) -> tuple[float, float, list]:
    """(key of the capacity, the capacity, the keys past it with flow <= jam_fraction x
    capacity), for ``flows`` mapping n or a density (veh/km) to a flow (veh/h); the peak is
    the first maximum in key order."""
    keys = sorted(flows)
    peak = max(keys, key=flows.__getitem__)
    capacity = flows[peak]
    return peak, capacity, [k for k in keys if k > peak and flows[k] <= jam_fraction * capacity]


def mean_flow(rows: list[dict], scenario: str, n: int) -> float:
    vals = [r['flow_veh_h'] for r in rows if r['scenario'] == scenario and r['n'] == n]
    return sum(vals) / len(vals)


class Sweep:
    """The adaptive grid of one family; its runs go to a :class:`scheduler.Runner` (with
    those of other sweeps, when a study runs several at once) and its journal,
    ``OUT/runs/``."""

    def __init__(self, args: argparse.Namespace, runner: scheduler.Runner,
                 label: str = '') -> None:
        self.args, self.runner, self.label = args, runner, label
        self.journal = scheduler.Journal(os.path.join(args.out, 'runs'))
        self.rows: list[dict] = []
        self.done: set[tuple[str, int]] = set()
        self.count: dict[tuple[str, int], int] = {}

    def start(self) -> None:
        """Submit the grid; the callbacks extend it as its points finish."""
        for scenario in self.args.scenarios:
            for n in self.args.grid:
                self.submit(scenario, n)

    def submit(self, scenario: str, n: int) -> None:
        a = self.args
        if (scenario, n) in self.count or not fits(scenario, a.family, n, a.seeds[0],
                                                   a.obstacles, a.cav_share,
                                                   a.truck_share, a.emergency):
            return
        self.count[(scenario, n)] = len(a.seeds)
        meas = load_scenario(scenario, a.family).measurement
        steps = meas.steps if a.steps is None else a.steps
        window = min(meas.window, steps) if a.window is None else a.window
        for seed in a.seeds:
            p = Point(scenario, a.family, a.safety, n, seed, steps, window,
                      a.engine, a.radio, a.incidents, a.obstacles, a.cav_share,
                      a.truck_share, a.emergency)
            self.runner.submit(run_point, p, self._finished, self.journal)

    def _finished(self, p: Point, row: dict) -> str:
        self.rows.append(row)
        key = (p.scenario, p.n)
        self.count[key] -= 1
        if self.count[key] == 0:
            self.done.add(key)
            self._extend(p.scenario)
        flag = '' if row['crashes'] == 0 and row['road_exits'] == 0 else '  UNSAFE'
        return (f'{self.label}{row["scenario"]:<17} n={row["n"]:4d} seed={row["seed"]} '
                f'flow={row["flow_veh_h"]:7.0f} veh/h v={row["mean_speed_m_s"]:5.2f} m/s '
                f'crashes={row["crashes"]} exits={row["road_exits"]} '
                f'({row["wall_time_s"]:.1f} s){flag}')

    def sorted_rows(self) -> list[dict]:
        """The rows by scenario (in --scenarios order), n and seed: the same whatever ran
        them and in whatever order they finished."""
        a = self.args
        return sorted(self.rows, key=lambda r: (a.scenarios.index(r['scenario']), r['n'],
                                                r['seed']))

    def _extend(self, scenario: str) -> None:
        """Grow the grid past its end while flow is not back to ~0; refine the jam point."""
        a = self.args
        ns = sorted(n for (s, n) in self.count if s == scenario)
        if any((scenario, n) not in self.done for n in ns):
            return
        peak, _, jam = peak_and_jam({n: mean_flow(self.rows, scenario, n) for n in ns},
                                    a.jam_fraction)
        if not jam and a.extend:
            last = ns[-1]
            for extra in (last + a.grid_step, last + 2 * a.grid_step):
                self.submit(scenario, extra)
        elif a.refine and jam:
            below = jam[0] - a.grid_step // 2
            if below > peak:
                self.submit(scenario, below)


def summarise(rows: list[dict], scenarios: list[str], jam_fraction: float) -> list[dict]:
    """Capacity, critical density and maximum density of each scenario's FD.

    The maximum density is the first density past the critical one at which the mean flow
    over seeds is <= jam_fraction x capacity; where the grid never got there, the last
    density simulated, with ``max_density_observed`` False. The plateau is the range of
    densities with mean flow >= PLATEAU_FRACTION x capacity.
    """
    out = []
    for s in scenarios:
        mine = [r for r in rows if r['scenario'] == s]
        if not mine:
            continue
        ns = sorted({r['n'] for r in mine})
        flows = {n: mean_flow(rows, s, n) for n in ns}
        dens = {n: next(r['density_veh_km'] for r in mine if r['n'] == n) for n in ns}
        peak, capacity, jam = peak_and_jam(flows, jam_fraction)
        plateau = [dens[n] for n in ns if flows[n] >= PLATEAU_FRACTION * capacity]
        out.append({'scenario': s, 'capacity_veh_h': round(capacity, 1),
                    'plateau_min_veh_km': min(plateau), 'plateau_max_veh_km': max(plateau),
                    'critical_density_veh_km': dens[peak],
                    'max_density_veh_km': dens[jam[0]] if jam else dens[ns[-1]],
                    'max_density_observed': bool(jam), 'points': len(ns),
                    'seeds': len({r['seed'] for r in mine}),
                    'crashes': sum(r['crashes'] for r in mine),
                    'road_exits': sum(r['road_exits'] for r in mine),
                    **published_summary(s, capacity, jam_fraction)})
    return out


def published_summary(scenario: str, capacity: float, jam_fraction: float) -> dict:
    """The published FD's capacity, critical and maximum density, and our capacity's
    difference from it in %, by :func:`summarise`'s rules; empty cells without one."""
    points = published_fd().get(scenario)
    if not points:
        return {}
    peak, published, jam = peak_and_jam(dict(points), jam_fraction)
    return {'published_capacity_veh_h': published,
            'published_critical_density_veh_km': peak,
            'published_max_density_veh_km': jam[0] if jam else '',
            'capacity_diff_pct': round(100.0 * (capacity / published - 1.0), 1)}


def versus_published(rows: list[dict], scenarios: list[str]) -> list[dict]:
    """Per scenario and published density we simulated: our mean flow over seeds (min,
    max) beside the published flow, and the difference in % where that flow is > 0."""
    out = []
    for s in scenarios:
        for dens, ref in published_fd().get(s, []):
            at = [r['flow_veh_h'] for r in rows
                  if r['scenario'] == s and abs(r['density_veh_km'] - dens) < 1e-9]
            if not at:
                continue
            mean = sum(at) / len(at)
            out.append({'scenario': s, 'density_veh_km': dens, 'flow_veh_h': round(mean, 1),
                        'flow_min_veh_h': min(at), 'flow_max_veh_h': max(at),
                        'seeds': len(at), 'published_flow_veh_h': ref,
                        'diff_pct': round(100.0 * (mean / ref - 1.0), 1) if ref > 0 else ''})
    return out


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    ap = argparse.ArgumentParser(
        prog='fd_sweep',
        description='Run the paper\'s experiment (Section 4.G): the fundamental diagrams of '
                    'the four scenarios, with crash and road-exit counts on every point.')
    ap.add_argument('--family', default='paper',
                    help='preset family: ' + ', '.join(family_names()) + ' (paper: the '
                         'text as written; authors2019: as the authors\' 2019 code ran '
                         'it; common_cx: the text with one c_x^ca = 5.0), optionally with '
                         'variants: +D adds a difference D of the authors\' code, -D_text '
                         'takes it back to the text, e.g. authors2019-omega_text '
                         '[%(default)s]')
    ap.add_argument('--scenarios', nargs='+', default=None,
                    help='scenario names (default: all four of the family)')
    ap.add_argument('--safety', choices=SAFETY_MODES, default='filter',
                    help='none: the strategy alone (as the paper writes it, or as the '
                         'authors\' code ran it); layer: our first safety layer; filter: '
                         'the 2-D safety filter, crash-free by construction (docs/safety.md) '
                         '[%(default)s]')
    ap.add_argument('--raw-strategy', dest='safety', action='store_const', const='none',
                    help='the same as --safety none')
    ap.add_argument('--seeds', nargs='+', type=int, default=[1],
                    help='seeds per point [%(default)s]')
    ap.add_argument('--steps', type=int, default=None,
                    help='K, steps per run [the family\'s: 6000, authors2019 5998; 600 '
                         'with --quick]')
    ap.add_argument('--window', type=int, default=None,
                    help='flow averaged over the last WINDOW steps [the family\'s: 1500, '
                         'authors2019 1498; 300 with --quick]')
    ap.add_argument('--grid', nargs='+', type=int, default=None,
                    help='numbers of vehicles (default: 50 100 ... 450; for the authors2019 '
                         'families also 425 and 475, the published grid)')
    ap.add_argument('--grid-step', type=int, default=50,
                    help='step of the grid extension past its end [%(default)s]')
    ap.add_argument('--no-extend', dest='extend', action='store_false',
                    help='do not extend the grid until flow is back to ~0')
    ap.add_argument('--no-refine', dest='refine', action='store_false',
                    help='do not add the point half a grid step below the jam')
    ap.add_argument('--jam-fraction', type=float, default=JAM_FRACTION,
                    help='flow <= this fraction of capacity counts as "back to ~0" '
                         '[%(default)s]')
    ap.add_argument('--jobs', type=int, default=os.cpu_count() or 1,
                    help='parallel worker processes [%(default)s]')
    scheduler.add_options(ap)
    ap.add_argument('--engine', default=engines.BATCH, choices=engines.names(),
                    help='batch: in-process engine; ros2 (registered by tf_metrics): every '
                         'point through the ROS 2 runtime (scripts/launch_ring.sh) '
                         '[%(default)s]')
    ap.add_argument('--out', default='results', help='output folder [%(default)s]')
    ap.add_argument('--title', default=None, help='plot title')
    ap.add_argument('--quick', action='store_true',
                    help='smoke run: n = 50 150 250 350 450, K = 600, window 300 (unless '
                         'given), one seed, no extension')
    ap.add_argument('--table-only', action='store_true',
                    help='run nothing: write the summary, the plot (and the page) from the '
                         'fd.csv in --out')
    ap.add_argument('--doc', default=None, metavar='PATH',
                    help='also write the sweep\'s page there (its tables, the plot copied '
                         'beside it, the command, machine and date that made them)')
    radio_options(ap)
    incident_options(ap)
    traffic_options(ap)
    args = ap.parse_args(argv)
    try:
        args.radio = radio_of(args)
    except ParameterError as exc:
        ap.error(str(exc))
    if args.radio != Radio() and args.engine != engines.BATCH:
        ap.error('the --v2v-* options need --engine batch (a distributed run with a radio: '
                 'scripts/launch_ring.sh --v2v-...)')
    if args.quick:
        args.grid = args.grid or [50, 150, 250, 350, 450]
        args.steps = 600 if args.steps is None else args.steps
        args.window = 300 if args.window is None else args.window
        args.seeds = args.seeds[:1]
        args.extend = args.refine = False
    default_grid = AUTHORS_GRID if args.family.startswith('authors2019') else range(50, 451, 50)
    args.grid = sorted(set(args.grid or default_grid))
    try:
        names = scenario_names(args.family)
    except ParameterError as exc:
        ap.error(f'--family: {exc}')
    args.scenarios = args.scenarios or names
    for s in args.scenarios:
        if s not in names:
            ap.error(f'unknown scenario {s!r}: accepted are ' + ', '.join(names))
    try:
        stops = incidents_of(args, load_scenario(args.scenarios[0], args.family).road)
    except ParameterError as exc:
        ap.error(str(exc))
    args.incidents, args.obstacles = stops['incidents'], stops['obstacles']
    if (args.incidents or args.obstacles) and args.engine != engines.BATCH:
        ap.error('--incident and --lane-drop need --engine batch (a distributed run with '
                 'them: scripts/launch_ring.sh --incident ...)')
    try:
        load_scenario(args.scenarios[0], args.family, radio=vars(args.radio),
                      incidents=args.incidents, obstacles=args.obstacles,
                      traffic={'cav_share': args.cav_share, 'truck_share': args.truck_share,
                               'emergency': args.emergency})
    except ParameterError as exc:
        ap.error(str(exc))
    args.mixed = args.cav_share < 1.0 or args.truck_share > 0.0 or args.emergency > 0
    if args.mixed and args.engine != engines.BATCH:
        ap.error('--cav-share below 1, --truck-share and --emergency need --engine batch '
                 '(the ROS 2 sweep\'s rows do not count crashes by cause, and SUMO has no '
                 'CAVs: scripts/launch_ring.sh takes them for one run)')
    if args.steps is not None and args.steps <= 0:
        ap.error(f'--steps={args.steps} is invalid: accepted range is an integer > 0')
    steps = args.steps or min(load_scenario(s, args.family).measurement.steps
                              for s in args.scenarios)
    if args.window is not None and not 0 < args.window <= steps:
        ap.error(f'--window={args.window} is invalid: accepted range is [1, {steps}]')
    if args.jobs < 1:
        ap.error(f'--jobs={args.jobs} is invalid: accepted range is an integer >= 1')
    args.backend = scheduler.backend_of(args, ap)
    if any(n < 1 for n in args.grid) or args.grid_step < 2:
        ap.error('--grid values must be >= 1 and --grid-step >= 2')
    if not 0 <= args.jam_fraction < 1:
        ap.error(f'--jam-fraction={args.jam_fraction} is invalid: accepted range is [0, 1)')
    return args


def run_kept(plans: list[tuple[str, list[str]]], rerun: bool, backend: scheduler.Backend,
             label: str) -> None:
    """Run the sweeps of ``plans`` ((name, argv) each), all at once on one runner, except
    those whose ``--out`` already holds a complete sweep of the same argv (its
    ``settings.json``, written when a sweep ends) and not ``rerun``.

    The runs of all sweeps share the workers, so none idles at the tail of one sweep;
    ``name`` labels a sweep's lines, ``label`` the progress display.
    """
    todo = []
    for name, argv in plans:
        args = parse_args(argv)
        if not rerun and kept(args.out, argv, name):
            continue
        todo.append((name, argv, args))
    if not todo:
        return
    print(f'{label}: {len(todo)} sweeps on {backend.describe()}', flush=True)
    with scheduler.Runner(backend, label) as runner:
        sweeps = [Sweep(args, runner, f'{name}: ') for name, _, args in todo]
        for sweep in sweeps:
            sweep.start()
        runner.run()
    for (name, argv, args), sweep in zip(todo, sweeps):
        print(f'\n{name}:')
        report(args, sweep.sorted_rows(),
               pages.command_line('tf_core.studies.experiment', argv))
        mark_complete(args.out, argv)


def kept(out: str, argv: list[str], name: str) -> bool:
    """Whether ``out`` holds a complete sweep of the options ``argv`` (its
    ``settings.json``, written by :func:`mark_complete`); says so under ``name``."""
    stamp = os.path.join(out, 'settings.json')
    if os.path.isfile(stamp):
        with open(stamp) as fh:
            if json.load(fh) == argv:
                print(f'{name}: complete, kept ({stamp})', flush=True)
                return True
    return False


def mark_complete(out: str, argv: list[str]) -> None:
    """Note in ``out`` that the sweep of the options ``argv`` there is complete."""
    with open(os.path.join(out, 'settings.json'), 'w') as fh:
        json.dump(argv, fh)


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    variant = SAFETY_LABELS[args.safety]
    steps = args.steps or "the family's"
    window = args.window or "the family's"
    print(f'fd_sweep: family={args.family} ({variant}), scenarios={" ".join(args.scenarios)}'
          f', grid={args.grid}, seeds={args.seeds}, K={steps}, window={window}, '
          f'on {args.backend.describe()}, engine={args.engine}, radio: '
          f'{radio_label(args.radio)}', flush=True)
    command = pages.command_line('tf_core.studies.experiment', argv)
    if args.table_only:
        fd_csv = os.path.join(args.out, 'fd.csv')
        if not os.path.isfile(fd_csv):
            print(f'fd_sweep: error: no {fd_csv}; run without --table-only', file=sys.stderr)
            return 1
        report(args, read_rows(fd_csv), command, table_only=True)
        return 0
    start = time.perf_counter()
    with scheduler.Runner(args.backend, 'fd_sweep') as runner:
        sweep = Sweep(args, runner)
        sweep.start()
        runner.run()
    report(args, sweep.sorted_rows(), command, time.perf_counter() - start)
    return 0


def report(args: argparse.Namespace, rows: list[dict], command: str,
           wall: float | None = None, table_only: bool = False) -> None:
    """Write a sweep's files into ``--out`` and print its summary: ``command`` made its
    ``rows`` (in ``wall`` seconds, where known: a study's sweeps share their workers); with
    ``table_only`` the rows came from its ``fd.csv``, and only what is drawn from them is
    written again."""
    os.makedirs(args.out, exist_ok=True)
    variant = SAFETY_LABELS[args.safety]
    summary = summarise(rows, args.scenarios, args.jam_fraction)
    fd_csv = os.path.join(args.out, 'fd.csv')
    summary_csv = os.path.join(args.out, 'fd_summary.csv')
    png = os.path.join(args.out, 'fd.png')
    versus_csv = os.path.join(args.out, 'fd_vs_published.csv')
    if not table_only:
        write_csv(fd_csv, FD_COLUMNS + (RADIO_COLUMNS if args.radio != Radio() else ())
                  + (INCIDENT_COLUMNS if args.incidents or args.obstacles else ())
                  + (MIXED_COLUMNS if args.mixed else ()), rows)
        pages.record(args.out, command, wall)
    write_csv(summary_csv, SUMMARY_COLUMNS, summary)
    write_csv(versus_csv, VERSUS_COLUMNS, versus_published(rows, args.scenarios))
    from .fd_plot import plot_fds
    radio = '' if args.radio == Radio() else f', radio: {radio_label(args.radio)}'
    if args.incidents or args.obstacles:
        road = load_scenario(args.scenarios[0], args.family).road
        radio += f', incidents: {incident_label(args.incidents, args.obstacles, road)}'
    if args.mixed:
        radio += (f', CAV share {args.cav_share:g}, truck share {args.truck_share:g}, '
                  f'{args.emergency} emergency')
    title = args.title or (f'TrafficFluid FDs ({args.family} presets, {variant}{radio}, '
                           f'K={rows[0]["steps"]}, {len(args.seeds)} seed(s))')
    plot_fds(rows, args.scenarios, png, title)
    print(f'\n{"scenario":<18} {"capacity":>10} {"crit. dens.":>12} {"max dens.":>10} '
          f'{"crashes":>8} {"exits":>6}   published: capacity, crit., max')
    for s in summary:
        mark = '' if s['max_density_observed'] else '>='
        ref = (f'{s["published_capacity_veh_h"]:>8.0f} ({s["capacity_diff_pct"]:+.1f} %) '
               f'{s["published_critical_density_veh_km"]:>5.0f} '
               f'{s["published_max_density_veh_km"]:>5}' if 'capacity_diff_pct' in s else '')
        print(f'{s["scenario"]:<18} {s["capacity_veh_h"]:>10.0f} '
              f'{s["critical_density_veh_km"]:>12.0f} {mark:>2}{s["max_density_veh_km"]:>8.0f} '
              f'{s["crashes"]:>8} {s["road_exits"]:>6}   {ref}')
    took = f', wall {wall:.1f} s' if wall is not None else ''
    print(f'\nwrote {fd_csv}, {summary_csv}, {versus_csv}, {png} ({len(rows)} runs{took})')
    if args.doc:
        from .fd_page import write
        write(args, command, rows, summary, png)
        print(f'wrote {args.doc}')
    unsafe = sum(r['crashes'] + r['road_exits'] for r in rows)
    if unsafe and args.safety != 'none':
        print(f'WARNING: {unsafe} crash/road-exit events with safety {args.safety}',
              file=sys.stderr)


if __name__ == '__main__':
    sys.exit(main())
