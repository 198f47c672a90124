"""docker/: the Dockerfile and compose file are well formed and point at things that exist.

Docker cannot run in the test environment, so this checks the files themselves: known
Dockerfile instructions, a pinned base image, COPY sources present (and not ignored), the
Python packages installed from requirements/python.txt through scripts/setup.sh in
TF_USE_SYSTEM_ROS=1 mode, and that compose services run executables declared in the
packages' setup.py (or, for the nodes still being written, the names agreed on).
"""

from __future__ import annotations

import ast
import fnmatch
import re
import shlex
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[2]
DOCKER = ROOT / 'docker'
INSTRUCTIONS = {'FROM', 'RUN', 'CMD', 'LABEL', 'EXPOSE', 'ENV', 'ADD', 'COPY', 'ENTRYPOINT',
                'VOLUME', 'USER', 'WORKDIR', 'ARG', 'ONBUILD', 'STOPSIGNAL', 'HEALTHCHECK',
                'SHELL'}


def dockerfile_instructions(path: Path) -> list[tuple[str, str]]:
    """(INSTRUCTION, arguments) of a Dockerfile: comments dropped, continuations joined."""
    out: list[tuple[str, str]] = []
    buf = ''
    for line in path.read_text().splitlines():
        s = line.strip()
        if not buf and (not s or s.startswith('#')):
            continue
        if buf and s.startswith('#'):
            continue
        if s.endswith('\\'):
            buf += s[:-1] + ' '
            continue
        buf += s
        word, _, rest = buf.partition(' ')
        out.append((word.upper(), rest.strip()))
        buf = ''
    assert not buf, 'dangling line continuation'
    return out


def console_scripts(package: str) -> set[str]:
    """Names in the console_scripts entry points of ros2_ws/src/<package>/setup.py."""
    tree = ast.parse((ROOT / 'ros2_ws' / 'src' / package / 'setup.py').read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.Dict):
            for k, v in zip(node.keys, node.values):
                if isinstance(k, ast.Constant) and k.value == 'console_scripts':
                    return {e.split('=')[0].strip() for e in ast.literal_eval(v)}
    return set()


@pytest.fixture(scope='module')
def instructions():
    return dockerfile_instructions(DOCKER / 'Dockerfile')


@pytest.fixture(scope='module')
def compose():
    return yaml.safe_load((DOCKER / 'compose.yaml').read_text())


def test_dockerfile_instructions_are_known(instructions):
    assert instructions, 'empty Dockerfile'
    assert instructions[0][0] == 'FROM'
    assert {i for i, _ in instructions} <= INSTRUCTIONS


def test_base_image_is_pinned_jazzy(instructions):
    froms = [a.split()[0] for i, a in instructions if i == 'FROM']
    assert len(froms) == 1
    image = froms[0]
    name, _, tag = image.partition('@')[0].partition(':')
    assert name == 'ros' and tag, f'{image}: no tag'
    assert tag != 'latest' and tag.startswith('jazzy-ros-base')
    assert '@sha256:' in image or tag.endswith('-noble'), 'pin the Ubuntu release too'


def _ignored(rel: str) -> bool:
    pats = [p.strip() for p in (DOCKER / 'Dockerfile.dockerignore').read_text().splitlines()
            if p.strip() and not p.startswith('#')]
    return any(fnmatch.fnmatch(rel, p) or rel.startswith(p.rstrip('/') + '/') for p in pats)


def test_copy_sources_exist_and_are_not_ignored(instructions):
    copies = [a for i, a in instructions if i in ('COPY', 'ADD')]
    assert copies
    for args in copies:
        parts = [p for p in shlex.split(args) if not p.startswith('--')]
        assert not any(p.startswith('--from') for p in shlex.split(args))
        for src in parts[:-1]:
            rel = src.rstrip('/')
            assert (ROOT / rel).exists(), f'COPY source {src} is not in the repository'
            assert not _ignored(rel), f'COPY source {src} is excluded by the dockerignore'


def test_python_packages_come_from_requirements_python_txt(instructions):
    copied = ' '.join(a for i, a in instructions if i == 'COPY')
    assert 'requirements/' in copied and 'scripts/' in copied
    env = ' '.join(a for i, a in instructions if i == 'ENV')
    assert re.search(r'\bTF_USE_SYSTEM_ROS=1\b', env)
    runs = [a for i, a in instructions if i == 'RUN']
    assert any('scripts/setup.sh' in r for r in runs)
    # ... and setup.sh, in that mode, installs exactly requirements/python.txt.
    setup = (ROOT / 'scripts' / 'setup.sh').read_text()
    block = setup[setup.index('if [ "$SYSTEM_ROS" = 1 ]'):]
    block = block[:block.index('else')]
    assert 'REQS=(requirements/python.txt)' in block
    assert (ROOT / 'requirements' / 'python.txt').is_file()


def test_default_cmd_runs_launch_ring(instructions):
    cmds = [a for i, a in instructions if i == 'CMD']
    assert len(cmds) == 1 and 'scripts/launch_ring.sh' in cmds[0]
    entry = [a for i, a in instructions if i == 'ENTRYPOINT']
    assert entry and (DOCKER / 'entrypoint.sh').is_file()
    text = (DOCKER / 'entrypoint.sh').read_text()
    assert 'TF_USE_SYSTEM_ROS=1' in text and 'scripts/env.sh' in text and 'exec "$@"' in text
    if not (ROOT / 'scripts' / 'launch_ring.sh').is_file():
        pytest.skip('scripts/launch_ring.sh is not written yet (another developer)')


def test_compose_services_network_and_domain(compose):
    services = compose['services']
    assert {'world', 'metrics', 'vehicles_a', 'vehicles_b', 'recorder'} <= set(services)
    domains = {s['environment']['ROS_DOMAIN_ID'] for s in services.values()}
    nets = {tuple(s['networks']) for s in services.values()}
    assert len(domains) == 1 and len(nets) == 1
    assert set(next(iter(nets))) <= set(compose['networks'])
    for s in services.values():
        assert s['build']['dockerfile'] == 'docker/Dockerfile'
        assert (DOCKER / s['build']['context'] / s['build']['dockerfile']).is_file()
        assert s['stop_signal'] == 'SIGINT'


def _runs(compose) -> dict[str, tuple[str, str, list[str]]]:
    out = {}
    for name, s in compose['services'].items():
        argv = shlex.split(s['command'])
        assert argv[:2] == ['ros2', 'run'], f'{name}: not a ros2 run command'
        out[name] = (argv[2], argv[3], argv[4:])
    return out


def test_compose_vehicle_hosts_cover_the_vehicles(compose):
    runs = _runs(compose)

    def param(args, name):
        for a in args:
            if a.startswith(name + ':='):
                return a.split(':=', 1)[1]
        raise AssertionError(f'no {name} parameter in {args}')
    n = param(runs['world'][2], 'vehicles')
    n = int(re.fullmatch(r'\$\{TF_VEHICLES:-(\d+)\}', n).group(1))
    ranges = sorted((int(param(a, 'first_id')), int(param(a, 'count')))
                    for p, e, a in runs.values() if e == 'vehicle_host')
    assert len(ranges) == 2
    ids = [i for first, count in ranges for i in range(first, first + count)]
    assert ids == list(range(n))
    # the recorder lets the world start only once it has matched all n command writers
    wait = yaml.safe_load(param(runs['recorder'][2], 'wait_for_publishers'))
    assert '/trafficfluid/vehicles/commands=${TF_VEHICLES:-%d}' % n in wait


def test_compose_commands_name_declared_executables(compose):
    for name, (pkg, exe, _) in _runs(compose).items():
        assert (ROOT / 'ros2_ws' / 'src' / pkg / 'setup.py').is_file(), f'{name}: {pkg}?'
        assert exe in console_scripts(pkg), f'{name}: {pkg} declares no executable {exe!r}'


def test_readme_has_the_commands():
    text = (DOCKER / 'README.md').read_text()
    for cmd in ('docker build -f docker/Dockerfile', 'docker compose -f docker/compose.yaml'):
        assert cmd in text
