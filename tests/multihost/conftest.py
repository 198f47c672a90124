"""Hosts made of Linux network namespaces: one per host, each with `lo` and an `eth0`
veth into a bridge that lives in a "switch" namespace of its own (the machine's own network
is never touched). Names are unique per test run (pid + counter); the namespaces, and with
them every veth and the bridge, are removed in the fixture's finalizer, even on failure.
Nodes run in them with `ip netns exec`, over Fast DDS (UDP) on a 10.213.0.0/24 subnet,
with one of three discovery modes: 'multicast' (ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET, the
default), 'static_peers' (LOCALHOST + ROS_STATIC_PEERS, no multicast route at all) or
'discovery_server' (fast-discovery-server on host a + ROS_DISCOVERY_SERVER, no multicast
route). ROS_DOMAIN_IDs 120-139.

Skipped, with the reason, where namespaces cannot be created (not root, no `ip`, or
`ip netns add` refused, e.g. in an unprivileged container)."""

from __future__ import annotations

import itertools
import os
import shutil
import signal
import subprocess
import time
from pathlib import Path

import pytest

INSTALL = Path(__file__).resolve().parents[2] / 'ros2_ws' / 'install'

_COUNTER = itertools.count()
_DOMAINS = itertools.cycle(range(120, 140))
SUBNET = '10.213.0'


def _ip(*args: str, check: bool = True) -> subprocess.CompletedProcess:
    return subprocess.run(['ip', *args], capture_output=True, text=True, check=check,
                          timeout=20)


def _why_no_netns() -> str | None:
    if shutil.which('ip') is None:
        return 'the `ip` command (iproute2) is not installed'
    if os.geteuid() != 0:
        return 'network namespaces need root (ip netns add)'
    probe = f'tfprobe{os.getpid()}'
    r = _ip('netns', 'add', probe, check=False)
    if r.returncode != 0:
        return f'`ip netns add` failed: {r.stderr.strip()}'
    _ip('netns', 'del', probe, check=False)
    return None


class Hosts:
    """Namespaces `<host><tag>` joined by a bridge in `sw<tag>`; nodes started in them."""

    def __init__(self, names: list[str], log_dir: Path, discovery: str = 'multicast') -> None:
        self.discovery = discovery
        self.tag = f'{os.getpid() % 100000}x{next(_COUNTER)}'
        self.switch = f'sw{self.tag}'
        self.ns = {h: f'{h}{self.tag}' for h in names}
        self.addr = {h: f'{SUBNET}.{i + 1}' for i, h in enumerate(names)}
        self.log_dir = log_dir
        self.procs: dict[str, subprocess.Popen] = {}
        self.domain = next(_DOMAINS)
        self.created: list[str] = []

    def build(self) -> None:
        sw = self.switch
        _ip('netns', 'add', sw)
        self.created.append(sw)
        _ip('-n', sw, 'link', 'add', 'br0', 'type', 'bridge')
        _ip('-n', sw, 'link', 'set', 'br0', 'type', 'bridge', 'mcast_snooping', '0')
        _ip('-n', sw, 'link', 'set', 'br0', 'up')
        for h, ns in self.ns.items():
            _ip('netns', 'add', ns)
            self.created.append(ns)
            _ip('-n', ns, 'link', 'set', 'lo', 'up')
            _ip('link', 'add', 'eth0', 'netns', ns, 'type', 'veth', 'peer', 'name', f'p{h}',
                'netns', sw)
            _ip('-n', sw, 'link', 'set', f'p{h}', 'master', 'br0')
            _ip('-n', sw, 'link', 'set', f'p{h}', 'up')
            _ip('-n', ns, 'addr', 'add', f'{self.addr[h]}/24', 'dev', 'eth0')
            _ip('-n', ns, 'link', 'set', 'eth0', 'up')
            if self.discovery == 'multicast':
                # SPDP discovery (239.255.0.1) leaves through eth0: there is no default route
                _ip('-n', ns, 'route', 'add', '224.0.0.0/4', 'dev', 'eth0')
        if self.discovery == 'discovery_server':
            self.server = shutil.which('fast-discovery-server')
            if self.server is None:
                pytest.skip('fast-discovery-server is not on PATH (Fast DDS tools)')
            host = next(iter(self.ns))
            log = open(self.log_dir / 'discovery_server.log', 'w')
            self.procs['discovery_server'] = subprocess.Popen(
                ['ip', 'netns', 'exec', self.ns[host], self.server, '-i', '0', '-l',
                 self.addr[host], '-p', '11811'], stdout=log, stderr=subprocess.STDOUT,
                start_new_session=True)
            log.close()

    def env(self, host: str) -> dict[str, str]:
        env = dict(os.environ)
        env.update(ROS_DOMAIN_ID=str(self.domain), ROS_AUTOMATIC_DISCOVERY_RANGE='SUBNET',
                   PYTHONUNBUFFERED='1', ROS_LOG_DIR=str(self.log_dir / 'ros'),
                   # UDP only: the namespaces share /dev/shm, and data must cross the veths
                   FASTDDS_BUILTIN_TRANSPORTS='UDPv4')
        env.pop('ROS_STATIC_PEERS', None)
        env.pop('ROS_DISCOVERY_SERVER', None)
        if self.discovery == 'static_peers':
            env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
            env['ROS_STATIC_PEERS'] = ';'.join(a for h, a in self.addr.items() if h != host)
        elif self.discovery == 'discovery_server':
            env['ROS_DISCOVERY_SERVER'] = f'{next(iter(self.addr.values()))}:11811'
        return env

    def start(self, host: str, name: str, pkg: str, exe: str, *params: str) -> None:
        path = INSTALL / pkg / 'lib' / pkg / exe
        if not path.is_file():
            pytest.skip(f'{path} not built (scripts/setup.sh)')
        args = ['ip', 'netns', 'exec', self.ns[host], str(path), '--ros-args']
        for p in params:
            args += (['-r', p[3:]] if p.startswith('-r ') else ['-p', p])
        log = open(self.log_dir / f'{name}.log', 'w')
        self.procs[name] = subprocess.Popen(args, stdout=log, stderr=subprocess.STDOUT,
                                            env=self.env(host), start_new_session=True)
        log.close()

    def log(self, name: str) -> str:
        f = self.log_dir / f'{name}.log'
        return f.read_text(errors='replace') if f.is_file() else ''

    def link(self, host: str, up: bool) -> None:
        """Cut (or restore) the host's cable: its port on the switch down (up)."""
        _ip('-n', self.switch, 'link', 'set', f'p{host}', 'up' if up else 'down')

    def wait(self, name: str, timeout_s: float) -> int:
        return self.procs[name].wait(timeout=timeout_s)

    def close(self) -> None:
        for p in self.procs.values():
            if p.poll() is None:
                try:
                    os.killpg(p.pid, signal.SIGTERM)
                except OSError:
                    pass
        t_end = time.monotonic() + 10
        for p in self.procs.values():
            try:
                p.wait(timeout=max(0.1, t_end - time.monotonic()))
            except subprocess.TimeoutExpired:
                os.killpg(p.pid, signal.SIGKILL)
                p.wait()
        for ns in reversed(self.created):
            _ip('netns', 'del', ns, check=False)
        self.created = []


@pytest.fixture
def hosts(tmp_path):
    why = _why_no_netns()
    if why is not None:
        pytest.skip(f'multi-host tests need network namespaces: {why}')
    made: list[Hosts] = []

    def make(*names: str, discovery: str = 'multicast') -> Hosts:
        h = Hosts(list(names), tmp_path, discovery)
        made.append(h)
        h.build()
        return h
    yield make
    for h in made:
        h.close()
    leftover = [h.switch for h in made if h.switch in _ip('netns', 'list').stdout]
    assert not leftover, f'namespaces left behind: {leftover}'
