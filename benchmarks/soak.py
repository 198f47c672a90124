#!/usr/bin/env python3
"""Soak benchmark of the distributed runtime (not in the default test run): a long run with
no injected fault must lose nothing and keep its memory flat.

    source scripts/env.sh && python benchmarks/soak.py          # n=450, K=6000: ~4-10 min
    python benchmarks/soak.py --vehicles 100 --steps 1000 --json results/soak.json

One scripts/launch_ring.sh run (world + metrics + P vehicle_host processes, markers off
unless --markers). Every --sample-s seconds the resident set (VmRSS) of each of the run's
processes (found by the run's ROS_LOG_DIR in /proc/*/environ) is sampled. Reported: steps/s
(the world's, step 1 to K), wall time, per process the peak RSS and the mean RSS of the
first and of the last quarter of the run (flat memory: last ~ first), and the lost / late /
rejected message counts from the result row (fallback_commands = commands never received,
frame_resends = frames re-sent after a timeout, late_commands, rejected_commands) and the
hosts' command counts (each must have sent count x K commands). Exit 1 when a count is
non-zero, a host sent fewer commands, the run failed, or memory grew by more than
--max-growth-mb in some process. The machine's load (uptime) is printed before and after.

Measured (2 loaded cores; load average 2.74 before, 4.64 after): n = 450,
K = 6000, 2 hosts: 44.2 steps/s, 141.6 s wall (step 0 after 3.1 s); 0 fallback, 0 resends,
0 late, 0 rejected, 0 gaps; each host sent exactly 225 x 6000 = 1 350 000 commands. RSS,
first -> last quarter (peak): world 85.5 -> 85.6 MB (85.6), metrics 96.6 -> 96.7 (96.7),
hosts 171.4 -> 171.4 (171.4) and 169.2 -> 169.3 (169.3): flat.
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
LAUNCH = ROOT / 'scripts' / 'launch_ring.sh'


def uptime() -> str:
    return subprocess.run(['uptime'], capture_output=True, text=True).stdout.strip()


def run_processes(tag: bytes) -> dict[int, str]:
    """pid -> node name ('world', 'vehicle_host_0', ...) of the run's live processes."""
    out = {}
    for p in Path('/proc').iterdir():
        if not p.name.isdigit():
            continue
        try:
            if tag not in (p / 'environ').read_bytes().split(b'\0'):
                continue
            argv = (p / 'cmdline').read_bytes().split(b'\0')
        except OSError:
            continue
        if b'--ros-args' not in argv:
            continue                         # the script's own helpers (tee, sed, sleep)
        exe = Path(argv[0].decode() if argv and argv[0] else '?').name
        if exe.startswith('python'):
            exe = Path(argv[1].decode()).name if len(argv) > 1 else exe
        name = exe
        for a in argv:
            m = re.match(rb'__node:=(\w+)', a)
            if m:
                name = m.group(1).decode()
        out[int(p.name)] = name
    return out


def rss_mb(pid: int) -> float | None:
    try:
        for line in Path(f'/proc/{pid}/status').read_text().splitlines():
            if line.startswith('VmRSS:'):
                return int(line.split()[1]) / 1024
    except OSError:
        return None
    return None


def summarise(samples: dict[str, list[tuple[float, float]]], t_run: float) -> dict[str, dict]:
    """Peak over the whole life; quarters over the running phase (from step 0 answered:
    the start-up, imports and node creation, is not the run)."""
    out = {}
    for name, every in sorted(samples.items()):
        pts = [(t, r) for t, r in every if t >= t_run] or every[-1:]
        if not pts:
            continue
        t0, t1 = pts[0][0], pts[-1][0]
        q = (t1 - t0) / 4
        first = [r for t, r in pts if t <= t0 + q] or [pts[0][1]]
        last = [r for t, r in pts if t >= t1 - q] or [pts[-1][1]]
        out[name] = {'samples': len(pts), 'peak_mb': round(max(r for _, r in every), 1),
                     'first_quarter_mb': round(sum(first) / len(first), 1),
                     'last_quarter_mb': round(sum(last) / len(last), 1)}
        out[name]['growth_mb'] = round(out[name]['last_quarter_mb']
                                       - out[name]['first_quarter_mb'], 1)
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--vehicles', type=int, default=450)
    ap.add_argument('--steps', type=int, default=6000)
    ap.add_argument('--processes', type=int, default=2, help='vehicle_host processes')
    ap.add_argument('--seed', type=int, default=1)
    ap.add_argument('--domain-id', type=int, default=139)
    ap.add_argument('--sample-s', type=float, default=1.0)
    ap.add_argument('--max-growth-mb', type=float, default=20.0)
    ap.add_argument('--markers', action='store_true', help='keep the markers node on')
    ap.add_argument('--json', help='also write the figures to this JSON file')
    a = ap.parse_args(argv)
    log_dir = Path(tempfile.mkdtemp(prefix='tf_soak.'))
    result = log_dir / 'result.csv'
    cmd = [str(LAUNCH), '--vehicles', str(a.vehicles), '--steps', str(a.steps), '--processes',
           str(a.processes), '--seed', str(a.seed), '--domain-id', str(a.domain_id),
           '--log-dir', str(log_dir), '--result', str(result), '--quiet']
    help_text = subprocess.run([str(LAUNCH), '--help'], capture_output=True, text=True).stdout
    if not a.markers and '--no-markers' in help_text:
        cmd.append('--no-markers')
    load_before = uptime()
    print(f'[soak] {load_before}\n[soak] {" ".join(cmd)}', flush=True)
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    tag = f'ROS_LOG_DIR={log_dir}/ros'.encode()
    samples: dict[str, list[tuple[float, float]]] = {}
    t0 = time.monotonic()
    t_run = None
    world_log = log_dir / 'world.log'
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            env=env)
    try:
        while proc.poll() is None:
            now = time.monotonic() - t0
            if t_run is None and world_log.exists() and \
                    'answered step 0' in world_log.read_text(errors='replace'):
                t_run = now
            for pid, name in run_processes(tag).items():
                r = rss_mb(pid)
                if r is not None:
                    samples.setdefault(name, []).append((now, r))
            time.sleep(a.sample_s)
    except KeyboardInterrupt:
        proc.terminate()
    out = proc.communicate()[0]
    wall = time.monotonic() - t0
    load_after = uptime()
    world = (log_dir / 'world.log').read_text(errors='replace') \
        if (log_dir / 'world.log').exists() else ''
    rate = re.search(r'done: \d+ steps \(([\d.]+) steps/s\)', world)
    startup = re.search(r'answered step 0 \(([\d.]+) s after start\)', world)
    row = next(csv.DictReader(open(result))) if result.exists() else {}
    sent = {}
    for f in sorted(log_dir.glob('vehicles_*.log')):
        m = re.search(r'(\d+) commands sent', f.read_text(errors='replace'))
        sent[f.stem] = int(m[1]) if m else None
    counts = {k: int(row.get(k, -1)) for k in ('fallback_commands', 'frame_resends',
                                                'late_commands', 'rejected_commands',
                                                'gap_steps')}
    mem = summarise(samples, t_run if t_run is not None else 0.0)
    fig = {'vehicles': a.vehicles, 'steps': a.steps, 'processes': a.processes,
           'returncode': proc.returncode, 'wall_s': round(wall, 1),
           'startup_s': float(startup[1]) if startup else None,
           'run_phase_from_s': None if t_run is None else round(t_run, 1),
           'steps_per_s': float(rate[1]) if rate else None, 'counts': counts,
           'commands_sent': sent, 'flow_veh_h': row.get('flow_veh_h'),
           'complete': row.get('complete'), 'memory': mem, 'load_before': load_before,
           'load_after': load_after, 'log_dir': str(log_dir)}
    if a.json:
        Path(a.json).parent.mkdir(parents=True, exist_ok=True)
        Path(a.json).write_text(json.dumps(fig, indent=2))
    expected, first = {}, 0
    for h in range(a.processes):                  # launch_ring.sh's contiguous blocks
        count = a.vehicles * (h + 1) // a.processes - first
        expected[f'vehicles_{h}'] = count * a.steps   # one command per vehicle, step 0..K-1
        first += count
    fig['commands_expected'] = expected
    ok = (proc.returncode == 0 and all(v == 0 for v in counts.values())
          and all(sent.get(k) is not None and sent[k] >= v for k, v in expected.items())
          and row.get('complete') == 'True'
          and all(m['growth_mb'] <= a.max_growth_mb for m in mem.values()))
    print(json.dumps(fig, indent=2))
    if not ok:
        print('[soak] FAILED (see above; launch output follows)\n' + out[-3000:])
    return 0 if ok else 1


if __name__ == '__main__':
    sys.exit(main())
