#!/usr/bin/env python3
"""Benchmark of the open-road batch engine (not a test): vehicle-steps per second.

A 3 km motorway of 10.2 m with an on-ramp (motorway_onramp's, its merge zone at 1500-1800
m), ``authors2019+passing`` with the safety filter (the bottleneck study's strategy) and
``authors2019`` without passing, at three constant demands that keep 300-600 vehicles on
the road; each run 3000 steps from an empty road (the first ~100 s fill it), the whole
run timed: entries, exits, the measurement and the exact safety monitor included. Each
figure is the best of ``--repeats`` runs, by wall-clock time and by this process's CPU
time (on a shared machine the wall figure is the share of a core the process got; the
load average is printed before and after); one process, one thread. The last line is
``vehicle_steps_per_s_roads=<value>`` (wall, the densest passing case).
"""

from __future__ import annotations

import argparse
import os
import sys
import time

from tf_core.params import load_scenario
from tf_core.sim import open_road

ROAD = {'length': 3000.0, 'on_ramps': [{'x0': 1500.0, 'x1': 1800.0, 'width': 3.4,
                                        'taper': 50.0, 'speed': 25.0}]}
# (upstream, ramp) veh/h
DEMANDS = ((9000.0, 1500.0), (12000.0, 1500.0), (14000.0, 2000.0))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--steps', type=int, default=3000)
    ap.add_argument('--repeats', type=int, default=3)
    args = ap.parse_args()
    print(f'load average before: {os.getloadavg()[0]:.2f} (cores: {os.cpu_count()}; '
          'one process, one core)')
    warm = load_scenario('motorway_onramp', road=ROAD, measurement={'steps': 20,
                                                                    'window': 20})
    open_road.run(warm, 1)                                    # this process: compiled
    print(f'{"family":>22} {"demand":>12} {"mean n":>7} {"end n":>6} {"veh-steps/s":>12} '
          f'{"per CPU-s":>12} {"CPU us/vs":>11} {"crashes":>7}  (best of {args.repeats}, '
          f'{args.steps} steps; wall and CPU time of this process)')
    last = 0.0
    for family in ('authors2019+passing', 'authors2019'):
        for up, ramp in DEMANDS:
            s = load_scenario('motorway_onramp', family, road=ROAD,
                              demand={'upstream': [[0, up]], 'ramps': [[[0, ramp]]]},
                              measurement={'steps': args.steps, 'window': args.steps})
            best, best_cpu, res = 0.0, 0.0, None
            for _ in range(args.repeats):
                start, cpu = time.perf_counter(), time.process_time()
                res = open_road.run(s, 1)
                best = max(best, res.vehicle_steps / (time.perf_counter() - start))
                best_cpu = max(best_cpu, res.vehicle_steps / (time.process_time() - cpu))
            print(f'{family:>22} {up:>6.0f}+{ramp:<5.0f} {res.vehicle_steps / args.steps:>7.0f} '
                  f'{res.present:>6d} {best:>12.0f} {best_cpu:>12.0f} {1e6 / best_cpu:>11.2f} '
                  f'{res.crashes:>7d}', flush=True)
            if family == 'authors2019+passing':
                last = best
    print(f'load average after: {os.getloadavg()[0]:.2f}')
    print(f'vehicle_steps_per_s_roads={last:.0f}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
