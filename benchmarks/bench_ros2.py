#!/usr/bin/env python3
"""Benchmark of the distributed ROS 2 runtime (not a test): steps/s and where the time goes.

    source scripts/env.sh && python benchmarks/bench_ros2.py            # ~2-3 min
    python benchmarks/bench_ros2.py --quick                             # main table only
    python benchmarks/bench_ros2.py --json results/bench_ros2.json

1. Micro-costs, in-process: deserialising a BeaconFrame (rclpy), decoding an AccelCommand
   (rclpy vs tf_common.cdr), the strategy for a host's vehicles (one shared call vs one
   call per vehicle), the world's integration step (advance + SafetyMonitor).
2. Distributed runs, scripts/launch_ring.sh --profile (world + metrics + P vehicle_host
   processes), n = 50, 150, 450: steps/s (from step 1 to K, the world's count) and per
   step: the world's barrier wait (wall: frame k sent -> last command of k in), its
   command callbacks (CPU), integration and publishing (wall), its CPU; each host's CPU,
   the CAVs' callbacks in CPU time: compute (one frame decode per host + the shared
   evaluation + lookups) and publish (serialise + DDS write). A host's CPU outside its
   callbacks is the executor and the DDS threads (deliveries of the frame to every CAV's
   reader, discovery, heartbeats).
3. Comparisons behind the defaults (skipped by --quick): V2V QoS best_effort vs reliable,
   EventsExecutor vs SingleThreadedExecutor, shared vs per-vehicle evaluation.
4. Recorded runs (``--record-loss``, only this): n = 300 and 450, K = 600, with and without
   ``--record``: the steps/s of both, and what the bag lacks, counted with an independent
   reader (the ``mcap`` packages, not rosbags): every (step, vehicle) AccelCommand of steps
   0..K-1 and every WorldState of steps 0..K must be there.

The figures move with the machine's load: it (``uptime``) is printed with them.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
LAUNCH = ROOT / 'scripts' / 'launch_ring.sh'


def uptime() -> str:
    try:
        return subprocess.run(['uptime'], capture_output=True, text=True).stdout.strip()
    except OSError:
        return 'load average: ' + ', '.join(f'{v:.2f}' for v in os.getloadavg())


def timeit(fn, number: int) -> float:
    """Seconds per call (best of 3 batches)."""
    best = float('inf')
    for _ in range(3):
        t = time.perf_counter()
        for _ in range(number):
            fn()
        best = min(best, (time.perf_counter() - t) / number)
    return best


# --- 1. micro-costs -------------------------------------------------------------------
def micro(ns: list[int]) -> list[dict]:
    from rclpy.serialization import deserialize_message, serialize_message
    from tf_core.model.kernel import accelerations_fn
    from tf_core.params import load_scenario
    from tf_core.safety.monitor import SafetyMonitor
    from tf_core.sim.kinematics import advance
    from tf_core.sim.placement import initial_state
    from tf_msgs.msg import AccelCommand, BeaconFrame
    from tf_common.arrays import f64, u32
    from tf_common.cdr import decode_accel_command

    sc = load_scenario('nominal_nudging')
    evaluate = accelerations_fn(sc.strategy, sc.road, 0.2)   # what the CAVs call
    out = []
    c = AccelCommand()
    c.header.frame_id, c.sender = 'ring', '/cav_007@host:12345'
    raw_c = serialize_message(c)
    cmd_rclpy = timeit(lambda: deserialize_message(raw_c, AccelCommand), 5000)
    cmd_cdr = timeit(lambda: decode_accel_command(raw_c), 5000)
    for n in ns:
        st = initial_state(sc, n, 1)
        m = BeaconFrame()
        m.vehicle_id = u32(st.vehicle_id)
        for k in ('x', 'y', 'vx', 'vy', 'length', 'width', 'desired_speed'):
            setattr(m, k, f64(getattr(st, k)))
        raw = serialize_message(m)
        half = np.arange(0, n, 2)
        mon = SafetyMonitor(sc.road.length, sc.road.width)
        cmd = evaluate(st)

        def world_step():
            new = advance(st, cmd.fx, cmd.fy, 0.2, sc.road.length)
            mon.observe(new)
        per_vehicle = timeit(lambda: evaluate(st, np.array([3])), 50)
        out.append({
            'n': n, 'frame_bytes': len(raw),
            'frame_deserialise_us': 1e6 * timeit(lambda: deserialize_message(raw, BeaconFrame),
                                                 500),
            'command_deserialise_rclpy_us': 1e6 * cmd_rclpy,
            'command_decode_cdr_us': 1e6 * cmd_cdr,
            'shared_eval_half_ms': 1e3 * timeit(lambda: evaluate(st, half), 20),
            'per_vehicle_eval_half_ms': 1e3 * per_vehicle * half.size,
            'world_step_ms': 1e3 * timeit(world_step, 50)})
    return out


# --- 2./3. distributed runs -----------------------------------------------------------
def launch(n: int, steps: int, processes: int, domain: int, extra: list[str],
           record: bool = False) -> dict:
    with tempfile.TemporaryDirectory(prefix='tf_bench_') as tmp:
        logs = Path(tmp) / 'logs'
        bag = Path(tmp) / 'bag'
        cmd = [str(LAUNCH), '--vehicles', str(n), '--steps', str(steps), '--seed', '1',
               '--processes', str(processes), '--domain-id', str(domain), '--log-dir',
               str(logs), '--quiet', '--profile', *extra]
        if record:
            cmd += ['--record', str(bag)]
        load0 = os.getloadavg()[0]
        t = time.perf_counter()
        proc = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                              text=True, timeout=1800)
        wall = time.perf_counter() - t
        if proc.returncode != 0:
            raise RuntimeError(f'launch_ring.sh failed ({proc.returncode}):\n'
                               + '\n'.join(proc.stdout.splitlines()[-20:]))
        world = (logs / 'world.log').read_text()
        rate = float(re.search(r'done: \d+ steps \(([\d.]+) steps/s\)', world).group(1))
        startup = float(re.search(r'answered step 0 \(([\d.]+) s after start', world).group(1))
        profiles = [json.loads(line.split('profile ', 1)[1])
                    for f in sorted(logs.glob('*.log')) for line in f.read_text().splitlines()
                    if 'profile {' in line]
        counters = re.search(r'fallback (\d+), late (\d+), rejected (\d+), resends (\d+)',
                             world).groups()
        lost = bag_losses(bag, n, steps) if record else None
    return {'lost': lost, 'n': n, 'steps': steps, 'processes': processes,
            'options': ' '.join(extra),
            'steps_per_s': rate, 'startup_s': startup, 'wall_s': wall,
            'load_1min': [load0, os.getloadavg()[0]], 'profiles': profiles,
            'fallback_late_rejected_resends': [int(v) for v in counters]}


def bag_losses(bag: Path, n: int, steps: int) -> dict:
    """What a recorded bag lacks, read with the mcap packages (not rosbags): commands of
    (step, vehicle) for steps 0..K-1, WorldStates of steps 0..K; duplicates counted too."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    commands: set[tuple[int, int]] = set()
    states: set[int] = set()
    dup = 0
    (path,) = bag.glob('*.mcap')
    with open(path, 'rb') as fh:
        for _, channel, _, msg in make_reader(
                fh, decoder_factories=[DecoderFactory()]).iter_decoded_messages(
                    topics=['/trafficfluid/vehicles/commands', '/trafficfluid/world/state']):
            if channel.topic.endswith('commands'):
                key = (msg.step, msg.vehicle_id)
                dup += key in commands
                commands.add(key)
            else:
                states.add(msg.step)
    want = {(k, v) for k in range(steps) for v in range(n)}
    return {'commands_expected': len(want), 'commands_lost': len(want - commands),
            'commands_repeated': dup, 'world_states_lost': len(set(range(steps + 1)) - states)}


def per_step(r: dict) -> dict:
    """ms per step of the profile sections."""
    k = r['steps']
    out = {}
    for p in r['profiles']:
        name, sec = p['node'], p['seconds']
        if name == 'world':
            out['world'] = {key: 1e3 * sec.get(key, 0.0) / k for key in
                            ('barrier_wait', 'command_callbacks', 'integrate', 'publish')}
            out['world']['cpu'] = 1e3 * p['cpu_s'] / k
        else:
            d = {key: 1e3 * sec.get(key, 0.0) / k for key in ('compute', 'publish',
                                                               'callbacks')}  # CPU
            d['cpu'] = 1e3 * p['cpu_s'] / k
            d['vehicles'] = p['vehicles']
            out[name] = d
    return out


def print_run(r: dict) -> None:
    ps = per_step(r)
    w = ps.get('world', {})
    print(f"n={r['n']:4d} K={r['steps']:4d} P={r['processes']} {r['options'] or 'defaults':28s}"
          f" {r['steps_per_s']:7.1f} steps/s  (startup {r['startup_s']:.1f} s, load "
          f"{r['load_1min'][0]:.1f}->{r['load_1min'][1]:.1f}; fallback/late/rejected/resends "
          f"{'/'.join(map(str, r['fallback_late_rejected_resends']))})")
    if w:
        print(f"    world ms/step: barrier wait {w['barrier_wait']:.1f} (its command callbacks "
              f"{w['command_callbacks']:.1f}), integrate {w['integrate']:.2f}, publish "
              f"{w['publish']:.2f}; CPU {w['cpu']:.1f}")
    for name, h in sorted(ps.items()):
        if name == 'world':
            continue
        print(f"    {name} ({h['vehicles']} CAVs) CPU ms/step: {h['cpu']:.1f} = callbacks "
              f"{h['callbacks']:.1f} (compute {h['compute']:.1f} + publish {h['publish']:.1f})"
              f" + executor/DDS {h['cpu'] - h['callbacks']:.1f}")


def record_loss(a: argparse.Namespace) -> int:
    """Section 4 (see the module docstring)."""
    print(f'load: {uptime()}  ({os.cpu_count()} CPUs)')
    print(f'4. recorded runs ({a.processes} vehicle processes, V2V best_effort, K = 600)')
    report = []
    for n in (300, 450):
        plain = launch(n, 600, a.processes, a.domain_id, [])
        rec = launch(n, 600, a.processes, a.domain_id, [], record=True)
        lost = rec['lost']
        cost = 100 * (1 - rec['steps_per_s'] / plain['steps_per_s'])
        print(f"n={n}: {plain['steps_per_s']:.1f} steps/s without --record, "
              f"{rec['steps_per_s']:.1f} with ({cost:.0f} % slower); bag: "
              f"{lost['commands_lost']} of {lost['commands_expected']} commands "
              f"lost, {lost['commands_repeated']} repeated, {lost['world_states_lost']} "
              f"WorldStates lost (load {rec['load_1min'][0]:.1f}->{rec['load_1min'][1]:.1f})")
        report.append({'plain': plain, 'recorded': rec})
    print(f'load after: {uptime()}')
    if a.json:
        Path(a.json).parent.mkdir(parents=True, exist_ok=True)
        Path(a.json).write_text(json.dumps(report, indent=1))
    return 0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--quick', action='store_true', help='micro-costs and the main table')
    ap.add_argument('--processes', type=int, default=2, help='vehicle processes [2]')
    ap.add_argument('--domain-id', type=int, default=16, help='ROS_DOMAIN_ID [16]')
    ap.add_argument('--scale', type=float, default=1.0, help='multiply the run lengths')
    ap.add_argument('--json', help='also write the figures to this JSON file')
    ap.add_argument('--record-loss', action='store_true',
                    help='only section 4: recorded runs, their speed and what the bags lack')
    a = ap.parse_args(argv)
    if a.record_loss:
        return record_loss(a)
    S = (lambda k: max(20, int(k * a.scale)))
    report: dict = {'uptime_before': uptime(), 'cpus': os.cpu_count()}
    print(f'load: {report["uptime_before"]}  ({report["cpus"]} CPUs)\n')

    print('1. micro-costs (in-process)')
    report['micro'] = micro([50, 150, 450])
    for m in report['micro']:
        print(f"  n={m['n']:4d}: BeaconFrame {m['frame_bytes']} B deserialise "
              f"{m['frame_deserialise_us']:.1f} us; AccelCommand rclpy "
              f"{m['command_deserialise_rclpy_us']:.1f} us vs cdr "
              f"{m['command_decode_cdr_us']:.1f} us; strategy for n/2 CAVs: shared "
              f"{m['shared_eval_half_ms']:.2f} ms vs per vehicle "
              f"{m['per_vehicle_eval_half_ms']:.1f} ms; world step {m['world_step_ms']:.2f} ms")

    print(f'\n2. distributed runs ({a.processes} vehicle processes, defaults: V2V best_effort, '
          'EventsExecutor, shared evaluation)')
    report['runs'] = []
    for n, k in ((50, 600), (150, 400), (450, 300)):
        r = launch(n, S(k), a.processes, a.domain_id, [])
        report['runs'].append(r)
        print_run(r)

    if not a.quick:
        print('\n3. comparisons')
        report['comparisons'] = []
        for n, k, extra in ((150, 400, ['--v2v-reliability', 'reliable']),
                            (450, 300, ['--v2v-reliability', 'reliable']),
                            (50, 100, ['--executor', 'single']),
                            (450, 60, ['--no-shared-evaluation'])):
            try:
                r = launch(n, S(k), a.processes, a.domain_id, extra)
            except (RuntimeError, subprocess.TimeoutExpired) as err:
                print(f'n={n} {" ".join(extra)}: FAILED {err}')
                continue
            report['comparisons'].append(r)
            print_run(r)
    report['uptime_after'] = uptime()
    print(f'\nload after: {report["uptime_after"]}')
    if a.json:
        Path(a.json).parent.mkdir(parents=True, exist_ok=True)
        Path(a.json).write_text(json.dumps(report, indent=1))
        print(f'wrote {a.json}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
