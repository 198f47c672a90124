"""Helpers of the end-to-end tests: scripts/launch_ring.sh with real node processes.

ROS_DOMAIN_IDs 20-39 belong to these tests (the node tests use 40-59), one per run.
"""

from __future__ import annotations

import itertools
import os
import signal
import subprocess
from pathlib import Path

import pytest
from proc_util import processes_of  # noqa: F401 (the tests import it from here)

ROOT = Path(__file__).resolve().parents[2]
LAUNCH = ROOT / 'scripts' / 'launch_ring.sh'
INSTALL = ROOT / 'ros2_ws' / 'install'
_DOMAINS = itertools.cycle(range(20, 40))


def node_env() -> dict[str, str]:
    env = dict(os.environ)
    env['ROS_DOMAIN_ID'] = str(next(_DOMAINS))
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    env['PYTHONUNBUFFERED'] = '1'
    return env


def executable(pkg: str, exe: str) -> str:
    path = INSTALL / pkg / 'lib' / pkg / exe
    if not path.is_file():
        pytest.skip(f'{path} not built (scripts/setup.sh)')
    return str(path)


class Launch:
    """Runs launch_ring.sh in a fresh domain with its logs under a temporary folder."""

    def __init__(self, tmp_path: Path) -> None:
        self.tmp = tmp_path
        self.log_dir = tmp_path / 'logs'

    def args(self, *extra: str) -> list[str]:
        return [str(LAUNCH), '--domain-id', str(next(_DOMAINS)), '--log-dir',
                str(self.log_dir), '--quiet', *extra]

    def __call__(self, *extra: str, timeout: float = 120) -> subprocess.CompletedProcess:
        try:
            proc = subprocess.run(self.args(*extra), stdout=subprocess.PIPE,
                                  stderr=subprocess.STDOUT, text=True, timeout=timeout)
        except subprocess.TimeoutExpired:
            left = processes_of(self.log_dir)   # the script is gone: end its nodes too
            for pid in left:
                try:
                    os.kill(pid, signal.SIGKILL)
                except ProcessLookupError:
                    pass
            raise AssertionError(f'launch_ring.sh did not end within {timeout:g} s; node '
                                 f'processes still running then: {left}') from None
        assert processes_of(self.log_dir) == [], 'node processes left behind'
        return proc

    def log(self, name: str) -> str:
        f = self.log_dir / f'{name}.log'
        return f.read_text() if f.is_file() else ''


@pytest.fixture
def launch(tmp_path):
    return Launch(tmp_path)
