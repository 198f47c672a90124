#!/usr/bin/env python3
"""Regenerate the transcripts of docs/ros2_runtime.md from real runs.

    source scripts/env.sh && python scripts/doc_transcripts.py [--doc FILE] [NAME ...]

Each transcript is a block of the document between ``<!-- transcript NAME -->`` and
``<!-- /transcript -->``; this script runs what the block shows (scripts/launch_ring.sh,
the ``ros2`` commands against the running nodes, executables started by hand) and writes
the block anew: the commands, their output as ``#`` lines, and a line naming the command,
the machine and the date. NAMEs: the blocks to regenerate (default: all).

``session`` and ``by_hand`` need the ``ros2`` command (a ROS 2 Jazzy install, or the
jazzy ros2cli built from source: ros2cli, ros2node, ros2topic, ros2param, ros2run, ros2pkg
and rosidl_runtime_py); ``launch``, ``incident`` and ``mixed`` need only this repository.
tests/test_doc_transcripts.py checks that every flow a transcript shows is the batch
engine's for the same options.
"""

from __future__ import annotations

import argparse
import datetime
import os
import platform
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import textwrap
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
LAUNCH = 'scripts/launch_ring.sh'
BLOCK = re.compile(r'(<!-- transcript (\w+) -->\n)(.*?)(<!-- /transcript -->)', re.S)
WIDTH = 92                 # output lines are wrapped to this many characters
LOG_TIME = re.compile(r'^\[(INFO|WARN|ERROR)\] \[\d+\.\d+\]', re.M)   # rclpy's log stamp


def machine() -> str:
    load = os.getloadavg()[0]
    return f'{platform.node()} ({os.cpu_count()} cores, load average {load:.1f})'


def stamp(name: str) -> str:
    return (f'(`python scripts/doc_transcripts.py {name}` on {machine()}, '
            f'{datetime.date.today().isoformat()})')


def comment(text: str) -> list[str]:
    """Output as comment lines: rclpy's log stamps left out, long lines wrapped."""
    out = []
    for line in LOG_TIME.sub(r'[\1]', text.rstrip('\n')).splitlines():
        out += textwrap.wrap(line, WIDTH, initial_indent='#   ', subsequent_indent='#     ',
                             break_on_hyphens=False) or ['#']
    return out


def env(domain: int) -> dict[str, str]:
    e = dict(os.environ)
    e.update(ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST',
             PYTHONUNBUFFERED='1')
    return e


def run(cmd: list[str], domain: int, timeout: float = 60, **kw) -> subprocess.CompletedProcess:
    return subprocess.run(cmd, cwd=ROOT, env=env(domain), stdout=subprocess.PIPE,
                          stderr=subprocess.STDOUT, text=True, timeout=timeout, **kw)


def need_ros2() -> None:
    if shutil.which('ros2') is None:
        sys.exit('doc_transcripts: this block needs the ros2 command (see --help)')


def launch_block() -> list[str]:
    args = ['--vehicles', '150', '--scenario', 'nominal_nudging', '--steps', '600',
            '--seed', '1']
    with tempfile.TemporaryDirectory() as tmp:
        p = run([LAUNCH, *args, '--quiet', '--log-dir', tmp], 91, timeout=600)
    if p.returncode != 0:
        sys.exit(f'doc_transcripts: launch_ring.sh failed:\n{p.stdout[-3000:]}')
    out = p.stdout.replace(tmp, 'LOG_DIR').splitlines()
    summary = next(line for line in out if line.startswith('[launch_ring] nominal_nudging'))
    return ['```bash', 'source scripts/env.sh          # optional: the script sources it itself',
            f'{LAUNCH} {" ".join(args)}', *comment(summary), *comment(out[-1]),
            'python -m tf_core.studies.experiment --engine ros2 --quick     # the FD sweep through ROS 2',
            '```', stamp('launch')]


def incident_block() -> list[str]:
    args = ['--vehicles', '100', '--family', 'authors2019+passing', '--steps', '1200',
            '--window', '600', '--seed', '1', '--incident', '300:0', '--lane-drop']
    with tempfile.TemporaryDirectory() as tmp:
        p = run([LAUNCH, *args, '--quiet', '--log-dir', tmp], 92, timeout=600)
        logs = [Path(tmp, f'{name}.log').read_text().splitlines()[0]
                for name in ('world', 'metrics')]
    if p.returncode != 0:
        sys.exit(f'doc_transcripts: launch_ring.sh failed:\n{p.stdout[-3000:]}')
    lines = ['```bash', f'{LAUNCH} {" ".join(args)}', *comment('\n'.join(logs)), '#   ...',
             *comment(p.stdout.splitlines()[-1])]
    plain = [a.replace('+passing', '') for a in args]
    for batch_args, why in ((args, ''), (plain, '     # without passing')):
        b = run([sys.executable, '-m', 'tf_core.run', *batch_args, '--quiet'], 92, timeout=600)
        if b.returncode != 0:
            sys.exit(f'doc_transcripts: tf_core.run failed:\n{b.stdout[-3000:]}')
        lines += [f'python -m tf_core.run {" ".join(batch_args)} --quiet{why}',
                  *comment(b.stdout.rstrip().splitlines()[-1])]
    return lines + ['```', stamp('incident')]


def mixed_block() -> list[str]:
    args = ['--vehicles', '100', '--family', 'authors2019+passing', '--steps', '1200',
            '--window', '600', '--seed', '1', '--cav-share', '0.8', '--truck-share', '0.1',
            '--emergency', '1']
    with tempfile.TemporaryDirectory() as tmp:
        p = run([LAUNCH, *args, '--quiet', '--log-dir', tmp], 93, timeout=600)
        world = Path(tmp, 'world.log').read_text().splitlines()
    if p.returncode != 0:
        sys.exit(f'doc_transcripts: launch_ring.sh failed:\n{p.stdout[-3000:]}')
    out = p.stdout.splitlines()
    shown = ([line for line in out if line.startswith('[launch_ring] mixed traffic')]
             + world[:1] + [line for line in world if 'answered step 0' in line
                            or 'crashes caused by' in line])
    lines = ['```bash', f'{LAUNCH} {" ".join(args)}', *comment('\n'.join(shown)), '#   ...',
             *comment(out[-1])]
    b = run([sys.executable, '-m', 'tf_core.run', *args, '--quiet'], 93, timeout=600)
    if b.returncode != 0:
        sys.exit(f'doc_transcripts: tf_core.run failed:\n{b.stdout[-3000:]}')
    lines += [f'python -m tf_core.run {" ".join(args)} --quiet',
              *comment(b.stdout.rstrip().splitlines()[-1])]
    return lines + ['```', stamp('mixed')]


# what the ros2 CLI says when the graph was not discovered yet (a loaded machine): try again
NOT_YET = ('does not appear to be published yet', 'Wait for service timed out')


def ros2(*args: str, domain: int, timeout: float = 60, tries: int = 3) -> str:
    for _ in range(tries):
        out = run(['ros2', *args], domain, timeout=timeout).stdout
        if not any(s in out for s in NOT_YET):
            break
    return out


def session_block() -> list[str]:
    need_ros2()
    domain = 17
    # long enough for the ros2 commands to find it running on a loaded machine
    args = ['--vehicles', '150', '--steps', '15000', '--domain-id', str(domain)]
    lines = ['```bash', f'{LAUNCH} {" ".join(args)} &',
             f'export ROS_DOMAIN_ID={domain} ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST']
    ros2('daemon', 'start', domain=domain)      # it knows the whole graph once discovered
    try:
        with tempfile.TemporaryDirectory() as tmp:
            out = _session(lines, domain, args, tmp)
    finally:
        ros2('daemon', 'stop', domain=domain)
    lines += ['wait                                # the run ends by itself',
              *comment(out.rstrip().splitlines()[-1]), '```', stamp('session')]
    return lines


def _session(lines: list[str], domain: int, args: list[str], tmp: str) -> str:
    """The ros2 commands against the run (appended to ``lines``); the run's output."""
    proc = subprocess.Popen([LAUNCH, *args, '--quiet', '--log-dir', tmp], cwd=ROOT,
                            env=env(domain), stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)
    world = Path(tmp, 'world.log')
    t_end = time.monotonic() + 120
    while 'answered step 0' not in (world.read_text() if world.exists() else ''):
        if time.monotonic() > t_end or proc.poll() is not None:
            proc.kill()
            sys.exit('doc_transcripts: the run did not start:\n' + proc.communicate()[0])
        time.sleep(0.2)
    time.sleep(5.0)              # the daemon discovers the run's 160 nodes meanwhile
    nodes = ros2('node', 'list', domain=domain).splitlines()
    cavs = [n for n in nodes if n.startswith('/cav_')]
    lines += ['ros2 node list', *comment('\n'.join(cavs[:3])),
              f'#   ...                    ({len(cavs)} /cav_<id> nodes in all)',
              *comment('\n'.join(n for n in nodes if not n.startswith('/cav_')))]
    hz = subprocess.run(['timeout', '-s', 'INT', '30', 'ros2', 'topic', 'hz',
                         '/trafficfluid/world/state'], cwd=ROOT, env=env(domain),
                        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    rates = hz.stdout.strip().split('average rate')
    lines += ['ros2 topic hz /trafficfluid/world/state     # steps per second; Ctrl-C',
              *comment('average rate' + rates[-1] if len(rates) > 1 else hz.stdout)]
    for cmd, keep in ((['topic', 'list', '-t'], None),
                      (['topic', 'info', '-v', '/trafficfluid/world/state'], 34),
                      (['param', 'get', '/world', 'vehicles'], None),
                      (['param', 'get', '/world', 'required_state_readers'], None),
                      (['topic', 'echo', '--once', '/trafficfluid/vehicles/commands'], None),
                      (['topic', 'echo', '--once', '/trafficfluid/metrics'], None),
                      (['topic', 'echo', '--once', '/trafficfluid/markers', '--field',
                        'markers'], 8)):
        text = comment(ros2(*cmd, domain=domain))
        lines += [f'ros2 {" ".join(cmd)}', *text[:keep]]
        if keep is not None and len(text) > keep:
            lines.append(f'#   ...                    ({len(text)} lines in all, wrapped)')
    out, _ = proc.communicate(timeout=900)
    return out


def by_hand_block() -> list[str]:
    need_ros2()
    domain = 93
    lines = ['```bash']
    for cmd in (['ros2', 'run', 'tf_vehicle', 'vehicle'],
                ['ros2', 'run', 'tf_vehicle', 'vehicle', '--ros-args', '-p', 'vehicel_id:=7'],
                ['ros2', 'run', 'tf_vehicle', 'vehicle', '--ros-args', '-p', 'vehicle_id:=7',
                 '-p', 'frame_timeout_s:=2.0']):
        p = run(cmd, domain)
        lines += [' '.join(cmd), *comment(p.stdout)]
    # the world started by hand, Ctrl-C after 3 s (SIGINT to its process group, as a
    # terminal sends it)
    cmd = ['ros2', 'run', 'tf_world', 'world', '--ros-args', '-p', 'vehicels:=3']
    p = subprocess.Popen(cmd, cwd=ROOT, env=env(domain), stdout=subprocess.PIPE,
                         stderr=subprocess.STDOUT, text=True, start_new_session=True)
    time.sleep(3.0)
    os.killpg(p.pid, signal.SIGINT)
    out, _ = p.communicate(timeout=30)
    lines += [' '.join(cmd) + '     # then Ctrl-C', *comment(out), '```', stamp('by_hand')]
    return lines


GENERATORS = {'launch': launch_block, 'session': session_block, 'by_hand': by_hand_block,
              'incident': incident_block, 'mixed': mixed_block}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--doc', default=str(ROOT / 'docs' / 'ros2_runtime.md'))
    ap.add_argument('names', nargs='*', choices=list(GENERATORS), default=[])
    a = ap.parse_args(argv)
    doc = Path(a.doc)
    text = doc.read_text()
    found = [m.group(2) for m in BLOCK.finditer(text)]
    unknown = [n for n in found if n not in GENERATORS]
    if unknown:
        sys.exit(f'doc_transcripts: {doc} has blocks of unknown transcripts: {unknown}')
    wanted = a.names or found
    for name in wanted:
        print(f'doc_transcripts: {name} ...', file=sys.stderr)
        body = '\n'.join(GENERATORS[name]()) + '\n'
        text = BLOCK.sub(lambda m: m.group(1) + body + m.group(4) if m.group(2) == name
                         else m.group(0), text)
    doc.write_text(text)
    print(f'doc_transcripts: {", ".join(wanted)} written to {doc}', file=sys.stderr)
    return 0


if __name__ == '__main__':
    sys.exit(main())
