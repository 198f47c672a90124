"""One batch run, with the options of ``scripts/launch_ring.sh``; the last line printed is
exactly ``flow_veh_h=<value>``, the value the launch script prints for the same options.

    python -m tf_core.run --vehicles 150 --scenario nominal_nudging --family authors2019 \\
        --steps 600 --seed 1 --v2v-loss 0.3 --v2v-latency 1
    python -m tf_core.run --vehicles 100 --family authors2019+passing --incident 500:0
    python -m tf_core.run --vehicles 120 --family authors2019 --cav-share 0.8
    python -m tf_core.run --scenario motorway_onramp --steps 3000 --out results/onramp

An open road (``--scenario`` one of the ``roads`` presets: docs/roads.md) runs with its
demand instead of n vehicles (``--upstream``, ``--ramp`` change it); its last line is the
flow at its most downstream detector over the run, and ``--out`` writes its measurement
(detectors, the heat map's cells, travel times, queues; CSV and plots).

The radio's receptions are drawn from the seed (:mod:`tf_core.radio.channel`), so the distributed
run, whose world node draws them the same way, gives the same flow.
"""

from __future__ import annotations

import argparse
import sys
import time

from .params import SAFETY_MODES, ParameterError, family_names, load_scenario, road_family, \
    road_names, scenario_names
from .radio.options import radio_of, radio_options
from .sim.engine import run
from .sim.options import demand_of, incident_options, incidents_of, traffic_of, \
    traffic_options


def _progress(quiet: bool):
    """The engines' progress callback: a line every K/10 steps (at least 100) on stderr
    with the rate since now, unless ``quiet``."""
    start = time.monotonic()

    def progress(step: int, steps: int) -> None:
        if not quiet and (step % max(100, steps // 10) == 0):
            rate = step / max(time.monotonic() - start, 1e-9)
            print(f'[run] step {step}/{steps} ({rate:.0f} steps/s)', file=sys.stderr)

    return progress


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog='python -m tf_core.run', description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('--vehicles', type=int, default=150, help='n, the ring [%(default)s]')
    ap.add_argument('--scenario', default='nominal_nudging',
                    help='preset: a ring scenario, or an open road (' + ', '.join(road_names())
                    + ') [%(default)s]')
    ap.add_argument('--family', default=None,
                    help='preset family: ' + ', '.join(family_names()) + ' [paper; an open '
                    "road: its preset's, authors2019+passing]")
    ap.add_argument('--steps', type=int, default=0,
                    help="K; 0 = the scenario's [%(default)s]")
    ap.add_argument('--window', type=int, default=0,
                    help="flow window in steps; 0 = the scenario's, capped at K "
                    '[%(default)s]')
    ap.add_argument('--seed', type=int, default=1, help='seed [%(default)s]')
    ap.add_argument('--safety', choices=SAFETY_MODES, default='filter',
                    help='what keeps the vehicles apart [%(default)s]')
    radio_options(ap)
    incident_options(ap)
    traffic_options(ap)
    g = ap.add_argument_group('open roads (docs/roads.md)')
    g.add_argument('--upstream', metavar='Q|T:Q,...', help='the upstream demand, veh/h '
                   "[the preset's]")
    g.add_argument('--ramp', action='append', default=[], metavar='Q|T:Q,...',
                   help="an on-ramp's demand, veh/h, one per on-ramp in order [the preset's]")
    g.add_argument('--length', type=float, metavar='M',
                   help="the road's length, m [the preset's]")
    g.add_argument('--out', help='write the measurement (CSV and plots) into this folder')
    ap.add_argument('--quiet', action='store_true', help='no progress on stderr')
    args = ap.parse_args(argv)
    if args.scenario in road_names():
        return _open_road(ap, args, argv)
    args.family = args.family or 'paper'
    try:
        if args.scenario not in scenario_names(args.family):
            raise ParameterError(f'scenario={args.scenario!r} is invalid: accepted are '
                                 + ', '.join(scenario_names(args.family)))
        base = load_scenario(args.scenario, args.family)
        k = args.steps or base.measurement.steps
        w = args.window or min(base.measurement.window, k)
        if args.vehicles < 1 or args.steps < 0 or args.window < 0 or w > k:
            raise ParameterError(f'vehicles={args.vehicles}, steps={args.steps}, window='
                                 f'{args.window} are invalid: accepted range is vehicles '
                                 '>= 1, steps >= 0, 0 <= window <= steps')
        radio = radio_of(args)
        scenario = load_scenario(args.scenario, args.family, strategy={'safety': args.safety},
                                 measurement={'steps': k, 'window': w},
                                 radio=vars(radio), **incidents_of(args, base.road),
                                 **traffic_of(args))
    except ParameterError as err:
        print(f'{ap.prog}: error: {err}', file=sys.stderr)
        return 2
    progress = _progress(args.quiet)
    try:
        r = run(scenario, args.vehicles, args.seed, progress=progress)
    except ParameterError as err:
        print(f'{ap.prog}: error: {err}', file=sys.stderr)
        return 2
    print(f'[run] {scenario.name} n={r.n} seed={r.seed} K={r.steps}: density '
          f'{r.density_veh_km:.1f} veh/km, speed {r.mean_speed_m_s:.2f} m/s, crossings '
          f'{r.detector_crossings}, crashes {r.crashes}, road exits {r.road_exits}, unsafe '
          f'pairs {r.unsafe_pairs}, filter changed {100 * r.filter_changed_share:.1f} % of '
          f'commands, froze {r.fallbacks} times ({r.wall_time_s:.1f} s)', file=sys.stderr)
    if scenario.traffic.mixed:
        print(f'[run] mixed traffic: {r.n - r.humans} CAVs, {r.humans} human drivers '
              f'(truck share {scenario.traffic.truck_share:g}); '
              f'crashes caused by a CAV {r.crashes_by_cav}, by a human {r.crashes_by_human}'
              + (f'; the emergency vehicles\' mean speed {r.emergency_speed_m_s:.2f} m/s, the '
                 f'other CAV cars\' {r.cav_speed_m_s:.2f}' if scenario.traffic.emergency
                 else ''), file=sys.stderr)
    print(f'flow_veh_h={r.flow_veh_h}')
    return 0


def _open_road(ap: argparse.ArgumentParser, args: argparse.Namespace,
               argv: list[str] | None) -> int:
    """One run of an open road (docs/roads.md)."""
    from .sim import open_road
    family = args.family or road_family(args.scenario)
    try:
        base = load_scenario(args.scenario, family)
        k = args.steps or base.measurement.steps
        if args.steps < 0:
            raise ParameterError(f'steps={args.steps} is invalid: accepted range is >= 0')
        demand = demand_of(args.upstream, args.ramp)
        road = {} if args.length is None else {'road': {'length': args.length}}
        scenario = load_scenario(args.scenario, family, strategy={'safety': args.safety},
                                 measurement={'steps': k, 'window': min(k, base.measurement
                                                                        .window)},
                                 radio=vars(radio_of(args)), demand=demand,
                                 **road, **incidents_of(args, base.road), **traffic_of(args))
    except ParameterError as err:
        print(f'{ap.prog}: error: {err}', file=sys.stderr)
        return 2
    progress = _progress(args.quiet)
    r = open_road.run(scenario, args.seed, progress=progress)
    print(f'[run] {scenario.name} ({family}) seed={r.seed} K={r.steps}: {r.counts_text()} '
          f'in {r.wall_time_s:.1f} s', file=sys.stderr)
    if args.out:
        from .studies.road_report import write
        command = 'python -m tf_core.run ' + ' '.join(sys.argv[1:] if argv is None else argv)
        for path in write(r, scenario, args.out, command):
            print(f'[run] wrote {path}', file=sys.stderr)
    print(f'flow_veh_h={r.flow_veh_h}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
