#!/usr/bin/env python3
"""Benchmark of the V2V radio (not a test): what an imperfect radio costs per step.

For nominal_nudging of the authors2019 family on the 1 km ring, n = 50, 150, 300 and 450,
one process, one thread, it times the pieces of one step of the batch engine on an
imperfect radio (loss 0.3, latency 1, range Delta): the channel (the draws and the range
cut of every ordered pair), the receivers' memory (storing the delivery), the per-receiver
evaluation as the batch engine runs it (each vehicle's view of the vehicles near it:
``local_receivers_kernel``) and, beside it, the reference that gives the same commands
(each vehicle's whole view: ``receivers_kernel``, what a CAV node runs), and the strategy
on a perfect radio on the same state. The timed steps are those of the radio study's own
run of that n (seed 1) after ``--warmup`` steps of it (default 2000: the stop-and-go
regime of the study's flow window, whose views are larger than those of the first steps).
The rates are vehicle-steps/s of the receivers alone and of the whole radio step (channel,
memory, receivers), and how many times the perfect radio's time that step takes. It
prints the bytes one frame carries for all receivers: the beacons (one BeaconFrame, as
with a perfect radio) and the packed reception mask (n^2 / 8 bytes). Each figure is the
mean over ``--steps`` steps (best of ``--repeats``, each from the same warmed-up run). The
last lines are ``radio_receivers_vehicle_steps_per_s_n450=<value>`` and
``radio_vehicle_steps_per_s_n450=<value>``.
"""

from __future__ import annotations

import argparse
import copy
import os
import time

import numpy as np

from tf_core.model.kernel import accelerations_fn
from tf_core.params import load_scenario
from tf_core.radio.channel import pack
from tf_core.road.neighbours import RingOrder
from tf_core.sim import engine

FAMILY, SCENARIO = 'authors2019', 'nominal_nudging'
BEACON_BYTES = 7 * 8 + 4        # x, y, vx, vy, length, width, desired_speed + the id


def warmed(n: int, warmup: int) -> tuple:
    """(scenario, AgedStrategy, state) of the lossy run of n vehicles (seed 1) after
    ``warmup`` steps of :func:`tf_core.sim.engine.run` (its last recorded state)."""
    sc = load_scenario(SCENARIO, FAMILY, radio={'loss': 0.3, 'latency': 1},
                       strategy={'safety': 'filter'})
    ag = engine.AgedStrategy(sc, n, 1)
    state = engine.init(sc, n, 1)
    if warmup:
        traj = engine.run(sc, n, 1, steps=warmup, record=True, evaluate=ag).trajectory
        state = state.replace(**{k: traj[k][-1] for k in ('x', 'y', 'vx', 'vy')})
    return sc, ag, state


def measure(sc, ag: engine.AgedStrategy, state, steps: int) -> dict[str, float]:
    """Mean seconds per step of each piece over the next ``steps`` steps of the run (``ag``
    and ``state`` are advanced)."""
    perfect = load_scenario(SCENARIO, FAMILY, strategy={'safety': 'filter'})
    n = state.n
    fn = accelerations_fn(perfect.strategy, perfect.road, perfect.measurement.time_step)
    times = {'channel': 0.0, 'memory': 0.0, 'receivers': 0.0, 'whole': 0.0, 'perfect': 0.0}
    packed = 0
    for k in range(ag.k, ag.k + steps + 20):
        t0 = time.perf_counter()
        delivery = ag.channel.transmit(k, state)
        t1 = time.perf_counter()
        if delivery is not None:
            ag.memory.receive(delivery, delivery.mask)
            packed = pack(delivery.mask).size
        ag.memory.record_own(k, state.x)
        t2 = time.perf_counter()
        own = {name: getattr(state, name) for name in ('x', 'y', 'vx', 'vy')}
        fixed = (state.length, state.width, state.desired_speed, state.vehicle_id)
        ring = RingOrder.of(state.x)
        fx, fy, _, _ = ag.receivers.commands(ag.memory, k, own, *fixed,
                                             index=(state.x, ring))
        t3 = time.perf_counter()
        whole = ag.receivers.commands(ag.memory, k, own, *fixed, ring.order)
        t4 = time.perf_counter()
        fn(state, ring=ring)
        t5 = time.perf_counter()
        if not (np.array_equal(whole[0], fx) and np.array_equal(whole[1], fy)):
            raise AssertionError(f'n={n}, step {k}: the local views differ from the whole')
        if k >= ag.k + 20:
            for name, dt in zip(times, (t1 - t0, t2 - t1, t3 - t2, t4 - t3, t5 - t4)):
                times[name] += dt / steps
        state = engine.step(state, engine.applied(fx, fy), sc)
    times['mask_bytes'] = packed
    return times


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('--steps', type=int, default=100, help='timed steps [%(default)s]')
    ap.add_argument('--repeats', type=int, default=3, help='best of [%(default)s]')
    ap.add_argument('--warmup', type=int, default=2000,
                    help='steps of the run before the timed ones [%(default)s]')
    args = ap.parse_args()
    if args.steps < 1 or args.repeats < 1 or args.warmup < 0:
        ap.error('--steps and --repeats must be >= 1, --warmup >= 0')
    print(f'load average {os.getloadavg()[0]:.2f}; {SCENARIO} ({FAMILY}), loss 0.3, '
          f'latency 1, range Delta; ms per step over steps {args.warmup + 20}-'
          f'{args.warmup + 20 + args.steps} of the run (best of {args.repeats})')
    print(f'{"n":>5} {"channel":>8} {"memory":>8} {"receivers":>10} {"(whole)":>8} '
          f'{"perfect":>8} {"receivers/s":>12} {"radio/s":>9} {"x perfect":>9} '
          f'{"frame B":>8} {"mask B":>7}  (/s: vehicle-steps)')
    rate = receivers = 0.0
    for n in (50, 150, 300, 450):
        start = warmed(n, args.warmup)
        runs = [measure(*copy.deepcopy(start), args.steps) for _ in range(args.repeats)]
        best = {k: min(r[k] for r in runs) for k in runs[0]}
        total = best['channel'] + best['memory'] + best['receivers']
        rate, receivers = n / total, n / best['receivers']
        print(f'{n:>5} {1e3 * best["channel"]:>8.2f} {1e3 * best["memory"]:>8.2f} '
              f'{1e3 * best["receivers"]:>10.2f} {1e3 * best["whole"]:>8.2f} '
              f'{1e3 * best["perfect"]:>8.2f} {receivers:>12.0f} {rate:>9.0f} '
              f'{total / best["perfect"]:>9.1f} {n * BEACON_BYTES:>8} '
              f'{int(best["mask_bytes"]):>7}', flush=True)
    print(f'load average {os.getloadavg()[0]:.2f}')
    print(f'radio_receivers_vehicle_steps_per_s_n450={receivers:.0f}')
    print(f'radio_vehicle_steps_per_s_n450={rate:.0f}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
