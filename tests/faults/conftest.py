"""Helpers of the fault-injection tests: real node processes, faults injected from outside.

ROS_DOMAIN_IDs 100-119 belong to these tests (tests/multihost uses 120-139), one per run.
"""

from __future__ import annotations

import itertools
import os
import re
import signal
import subprocess
import time
from pathlib import Path

import pytest
from proc_util import default_sigint, processes_of  # noqa: F401 (tests import it here)

ROOT = Path(__file__).resolve().parents[2]
LAUNCH = ROOT / 'scripts' / 'launch_ring.sh'
INSTALL = ROOT / 'ros2_ws' / 'install'


_DOMAINS = itertools.cycle(range(100, 120))


def _launch_defaults() -> list[str]:
    """--no-markers where the script has it: these tests count the world's WorldState
    readers themselves (metrics, recorder), and the markers node would be one more."""
    try:
        out = subprocess.run([str(LAUNCH), '--help'], capture_output=True, text=True,
                             timeout=10).stdout
    except (OSError, subprocess.SubprocessError):
        return []
    return ['--no-markers'] if '--no-markers' in out else []


LAUNCH_DEFAULTS = _launch_defaults()


def next_domain() -> int:
    return next(_DOMAINS)


def node_env(domain: int) -> dict[str, str]:
    env = dict(os.environ)
    env['ROS_DOMAIN_ID'] = str(domain)
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    env['PYTHONUNBUFFERED'] = '1'
    return env


def exe(pkg: str, name: str) -> str:
    path = INSTALL / pkg / 'lib' / pkg / name
    if not path.is_file():
        pytest.skip(f'{path} not built (scripts/setup.sh)')
    return str(path)


def barrier_params(step_timeout_s: float, max_resends: int, drop_after: int) -> list[str]:
    """launch_ring.sh options of the world's lock-step policy (tf_world/lockstep.py), with a
    progress line every 20 steps."""
    return ['--world-param', f'step_timeout_s:={step_timeout_s}',
            '--world-param', f'max_resends:={max_resends}',
            '--world-param', f'drop_after:={drop_after}', '--world-param', 'log_every:=20']


def log_ids(pattern: str, log: str) -> list[tuple[int, int]]:
    """(step, vehicle id) of each id in the log lines that match ``pattern`` (two groups:
    the step, and the ids as 'a, b, ...')."""
    return [(int(step), int(v)) for step, ids in re.findall(pattern, log)
            for v in ids.split(',')]


def wait_for(predicate, timeout_s: float, period_s: float = 0.1) -> bool:
    t_end = time.monotonic() + timeout_s
    while time.monotonic() < t_end:
        if predicate():
            return True
        time.sleep(period_s)
    return bool(predicate())


def cmdline(pid: int) -> str:
    try:
        return Path(f'/proc/{pid}/cmdline').read_bytes().replace(b'\0', b' ').decode()
    except OSError:
        return ''


class Launch:
    """launch_ring.sh in a fresh domain (100-119), logs under the test's tmp folder."""

    def __init__(self, tmp_path: Path) -> None:
        self.log_dir = tmp_path / 'logs'
        self.domain = next_domain()
        self.proc: subprocess.Popen | None = None

    def args(self, *extra: str, quiet: bool = True) -> list[str]:
        return [str(LAUNCH), '--domain-id', str(self.domain), '--log-dir', str(self.log_dir),
                *(['--quiet'] if quiet else []), *LAUNCH_DEFAULTS, *extra]

    def start(self, *extra: str, quiet: bool = True) -> subprocess.Popen:
        """The script in a session of its own: its process group stands for a terminal's
        foreground job (``quiet=False``: the nodes' output on its stdout too)."""
        self.proc = subprocess.Popen(self.args(*extra, quiet=quiet), stdout=subprocess.PIPE,
                                     stderr=subprocess.STDOUT, text=True,
                                     preexec_fn=default_sigint, start_new_session=True)
        return self.proc

    def run(self, *extra: str, timeout: float = 120) -> subprocess.CompletedProcess:
        proc = subprocess.run(self.args(*extra), stdout=subprocess.PIPE,
                              stderr=subprocess.STDOUT, text=True, timeout=timeout)
        assert processes_of(self.log_dir) == [], 'node processes left behind'
        return proc

    def log(self, name: str) -> str:
        f = self.log_dir / f'{name}.log'
        return f.read_text(errors='replace') if f.is_file() else ''

    def node_pid(self, needle: str) -> int | None:
        for pid in processes_of(self.log_dir):
            if needle in cmdline(pid):
                return pid
        return None

    def cleanup(self) -> None:
        if self.proc is not None and self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.communicate(timeout=30)
            except subprocess.TimeoutExpired:
                self.proc.kill()
        for pid in processes_of(self.log_dir):
            try:
                os.killpg(pid, signal.SIGKILL)
            except OSError:
                pass


@pytest.fixture
def launch(tmp_path):
    ln = Launch(tmp_path)
    yield ln
    ln.cleanup()


class Nodes:
    """Node executables started by hand (no launch script), each in a session of its own,
    in a fresh domain (100-119), logs under the test's tmp folder."""

    def __init__(self, tmp_path: Path) -> None:
        self.dir = tmp_path
        self.env = node_env(next_domain())
        self.env['ROS_LOG_DIR'] = str(tmp_path / 'ros')
        self.procs: dict[str, subprocess.Popen] = {}

    def start(self, name: str, pkg: str, exe_name: str, *params: str) -> None:
        """``params``: 'name:=value' parameters, '-r from:=to' remaps."""
        args = [exe(pkg, exe_name), '--ros-args']
        for p in params:
            args += ['-r', p[3:]] if p.startswith('-r ') else ['-p', p]
        with open(self.dir / f'{name}.log', 'w') as log:
            self.procs[name] = subprocess.Popen(args, stdout=log, stderr=subprocess.STDOUT,
                                                env=self.env, start_new_session=True,
                                                preexec_fn=default_sigint)

    def log(self, name: str) -> str:
        f = self.dir / f'{name}.log'
        return f.read_text(errors='replace') if f.is_file() else ''

    def kill(self, name: str, sig: int = signal.SIGKILL) -> None:
        """Send ``sig`` to the node's process group and wait for it to exit."""
        os.killpg(self.procs[name].pid, sig)
        self.procs[name].wait(timeout=20)

    def close(self) -> None:
        for p in self.procs.values():
            if p.poll() is None:
                os.killpg(p.pid, signal.SIGKILL)
                p.wait()


@pytest.fixture
def nodes(tmp_path):
    n = Nodes(tmp_path)
    yield n
    n.close()
