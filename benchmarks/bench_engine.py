#!/usr/bin/env python3
"""Benchmark of the batch engine (not a test): vehicle-steps per second, full-sweep wall time.

Prints, for n = 50, 150, 300, 450 (nominal_nudging, one full K = 6000 run each, one core),
the wall time and vehicle-steps per second, then times the full four-FD sweep of the
``paper`` family (one seed, all cores) unless --no-sweep. Figures depend on the machine
and its load; the load average is printed with them.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time

from tf_core.engine import run
from tf_core.params import load_scenario


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--sizes', nargs='+', type=int, default=[50, 150, 300, 450])
    ap.add_argument('--steps', type=int, default=6000)
    ap.add_argument('--scenario', default='nominal_nudging')
    ap.add_argument('--no-sweep', action='store_true', help='skip the full-sweep timing')
    args = ap.parse_args()
    print(f'load average before: {os.getloadavg()[0]:.2f} (cores: {os.cpu_count()})')
    print(f'{"n":>5} {"steps":>6} {"wall_s":>8} {"veh-steps/s":>12} {"ms/step":>8}')
    for n in args.sizes:
        sc = load_scenario(args.scenario)
        start = time.perf_counter()
        r = run(sc, n, seed=1, steps=args.steps)
        wall = time.perf_counter() - start
        print(f'{n:>5} {args.steps:>6} {wall:>8.2f} {n * args.steps / wall:>12.0f} '
              f'{1000 * wall / args.steps:>8.2f}   (flow {r.flow_veh_h:.0f} veh/h, '
              f'crashes {r.crashes})', flush=True)
    if not args.no_sweep:
        out = os.path.join('results', 'bench_sweep')
        start = time.perf_counter()
        subprocess.run([sys.executable, '-m', 'tf_core.experiment', '--family', 'paper',
                        '--seeds', '1', '--out', out], check=True, stdout=subprocess.DEVNULL)
        wall = time.perf_counter() - start
        print(f'full four-FD sweep (paper family, 1 seed, K = 6000, {os.cpu_count()} jobs): '
              f'{wall:.1f} s wall; results in {out}/')
    print(f'load average after: {os.getloadavg()[0]:.2f}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
