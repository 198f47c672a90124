#!/usr/bin/env python3
"""Benchmark of the batch engine (not a test): vehicle-steps per second on one core.

One process, one thread: the figures are per core. For nominal_nudging of the headline
family (authors2019): n = 50 and 200 (flowing) and 450 (jammed with safety on) on the 1 km
ring, full K = 6000 runs, safety on (the preset's ``Strategy.safety``), off ('none') and
on with passing (``authors2019+passing``); then a 10 km ring with 2,000 vehicles (the road of the preset) and with 10,000 (a road
widened to 34 m, ten starting zones, so that they fit), 300 steps each. Each figure is
the best of ``--repeats`` runs (the machine is shared; the load average is printed before
and after). The compile time is measured apart, in fresh processes with an empty numba
cache (compiling) and with the cache just written (loading it, what every later CLI run
pays). The last line is ``vehicle_steps_per_s_n200=<value>`` (flowing ring, safety on).
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time

from tf_core.params import load_scenario
from tf_core.sim.engine import run

FAMILY = 'authors2019'
SCENARIO = 'nominal_nudging'

# What a fresh process pays before its first step: imports and the kernel's first call.
FIRST_CALL = '''
import time
t0 = time.perf_counter()
from tf_core.sim.engine import run
from tf_core.params import load_scenario
t1 = time.perf_counter()
run(load_scenario('nominal_nudging'), 20, seed=1, steps=2)
print(t1 - t0, time.perf_counter() - t1)
'''


def _first_call(cache_dir: str) -> tuple[float, float]:
    env = dict(os.environ, NUMBA_CACHE_DIR=cache_dir)
    out = subprocess.run([sys.executable, '-c', FIRST_CALL], env=env, check=True,
                         capture_output=True, text=True).stdout.split()
    return float(out[0]), float(out[1])


def _rate(scenario, n: int, steps: int, repeats: int) -> tuple[float, object]:
    """(best vehicle-steps/s, the RunResult of the last repeat)."""
    best = 0.0
    for _ in range(repeats):
        start = time.perf_counter()
        res = run(scenario, n, seed=1, steps=steps)
        best = max(best, n * steps / (time.perf_counter() - start))
    return best, res


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--steps', type=int, default=6000, help='steps of the 1 km runs')
    ap.add_argument('--ring-steps', type=int, default=300, help='steps of the 10 km runs')
    ap.add_argument('--repeats', type=int, default=3)
    ap.add_argument('--sweep', action='store_true',
                    help='also time the full four-FD sweep of the paper family (1 seed)')
    args = ap.parse_args()
    print(f'load average before: {os.getloadavg()[0]:.2f} (cores: {os.cpu_count()}; '
          'one process, one core)')
    with tempfile.TemporaryDirectory() as cache:
        imports, compiling = _first_call(cache)
        _, loading = _first_call(cache)
    print(f'first call of the kernel: {compiling:.2f} s compiling (empty cache), '
          f'{loading:.2f} s loading the cache; imports {imports:.2f} s')
    run(load_scenario(SCENARIO, FAMILY), 20, seed=1, steps=2)     # this process: warm
    print(f'{"ring":>6} {"safety":>7} {"n":>6} {"steps":>6} {"veh-steps/s":>12} '
          f'{"us/step":>8} {"mean v":>7} {"flow":>6}  (best of {args.repeats}; {FAMILY} '
          f'{SCENARIO})')
    rates = {}
    cases = [('1 km', safety, n, args.steps, {}) for safety in ('on', 'off', 'passing')
             for n in (50, 200, 450)]
    cases += [('10 km', 'on', 2000, args.ring_steps, {'road': {'length': 10000.0}}),
              ('10 km', 'on', 10000, args.ring_steps,
               {'road': {'length': 10000.0, 'width': 34.0}})]
    for ring, safety, n, steps, road in cases:
        overrides = dict(road)
        if safety == 'off':
            overrides['strategy'] = {'safety': 'none'}
        family = FAMILY + '+passing' if safety == 'passing' else FAMILY
        sc = load_scenario(SCENARIO, family, **overrides)
        rate, res = _rate(sc, n, steps, args.repeats if n <= 450 else 1)
        rates[(ring, safety, n)] = rate
        label = {'on': sc.strategy.safety, 'off': 'none', 'passing': '+passing'}[safety]
        print(f'{ring:>6} {label:>7} {n:>6} {steps:>6} {rate:>12.0f} {1e6 * n / rate:>8.1f} '
              f'{res.mean_speed_m_s:>7.2f} {res.flow_veh_h:>6.0f}', flush=True)
    print('cost per vehicle-step (us), safety on: '
          + ', '.join(f'{ring} n={n}: {1e6 / rate:.2f}'
                      for (ring, safety, n), rate in rates.items() if safety == 'on'))
    print('passing (filter on) against the filter alone, per vehicle-step: '
          + ', '.join(f'n={n}: x{rates[("1 km", "on", n)] / rates[("1 km", "passing", n)]:.2f}'
                      for n in (50, 200, 450)))
    if args.sweep:
        out = os.path.join('results', 'bench_sweep')
        start = time.perf_counter()
        subprocess.run([sys.executable, '-m', 'tf_core.studies.experiment', '--family', 'paper',
                        '--seeds', '1', '--no-resume', '--out', out], check=True,
                       stdout=subprocess.DEVNULL)
        print(f'full four-FD sweep (paper family, 1 seed, {os.cpu_count()} jobs): '
              f'{time.perf_counter() - start:.1f} s wall; results in {out}/')
    print(f'load average after: {os.getloadavg()[0]:.2f}')
    print(f'vehicle_steps_per_s_n200={rates[("1 km", "on", 200)]:.0f}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
