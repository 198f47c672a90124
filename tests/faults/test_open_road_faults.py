"""Open roads, end to end (scripts/launch_ring.sh, real processes), beyond the demand's
vehicles: a vehicle host SIGKILLed while vehicles enter (the world drops its vehicles from
the barrier, rule 4 of tf_world/lockstep.py, marks its pool lost and gives the entering
vehicles to the live pool; the dead host's vehicles brake to a stop and stay, obstacles
that the others pass or, where passing stalls, queue behind, and the run finishes); CAVs started by hand that ask to enter (one
gets in, drives and leaves; one is refused, told why)."""

from __future__ import annotations

import os
import re
import signal
import subprocess

import numpy as np
import pytest

from .conftest import barrier_params, exe, log_ids, node_env, wait_for

pytestmark = pytest.mark.e2e

K = 1500
# ~55 vehicles over 100 s on motorway_onramp's 4 km, sparse enough to be passed
DEMAND = ['--upstream', '0:2000,100:2000,101:0', '--ramp', '0']


def test_a_host_killed_while_vehicles_enter(launch, tmp_path):
    npz = tmp_path / 'road.npz'
    p = launch.start('--scenario', 'motorway_onramp', '--steps', str(K), '--seed', '4',
                     *DEMAND, '--processes', '2', '--dump-npz', str(npz),
                     *barrier_params(1.0, 0, 2))
    assert wait_for(lambda: re.search(r'step (2[4-9]|[3-9][0-9])0/', launch.log('world')),
                    120), launch.log('world')
    victim = launch.node_pid('__node:=vehicle_host_1')   # not the world (required_hosts)
    assert victim is not None
    os.killpg(victim, signal.SIGKILL)
    out, _ = p.communicate(timeout=180)
    assert p.returncode == 0, out
    assert 'vehicles_1 was killed (status 137)' in out
    assert out.strip().splitlines()[-1].startswith('flow_veh_h=')
    world = launch.log('world')
    lost = re.search(r'step (\d+): pool 1 \(vehicle_host_1\) is lost', world)
    assert lost, world
    loss = int(lost[1])
    dropped = {v for _, v in log_ids(r'step (\d+): vehicle ids \[([0-9, ]+)\] fell back '
                                     r'2 steps in a row', world)}
    rejoined = {v for _, v in log_ids(r'step (\d+): vehicle ids \[([0-9, ]+)\] answered '
                                      r'again', world)}
    dead = dropped - rejoined
    assert dead and f'done: {K} steps' in world
    road = np.load(npz)
    on = ~np.isnan(road['x'])
    entry = on.argmax(axis=0)
    ends = np.flatnonzero(on[-1])
    # the dead host's vehicles still on the road have stopped and stayed
    stuck = sorted(set(ends.tolist()) & dead)
    assert stuck and np.all(road['vx'][-1, stuck] == 0.0), road['vx'][-1, stuck]
    # the vehicles that entered after the loss were all driven (none dropped: each drove
    # on far beyond the ~70 m a dropped one brakes to a stop in), and most of them passed
    # the stopped ones and left the road, or else all those still on it wait, stopped,
    # in a queue just behind stopped ones of the dead host (passing can stall behind two
    # of them stopped side by side, depending on where the kill leaves them)
    after = np.flatnonzero(entry > loss + 1)
    assert after.size >= 5 and not dead & set(after.tolist())
    x = road['x'][:, after]
    driven = np.nanmax(x, axis=0) - x[entry[after], np.arange(after.size)]
    assert np.all(driven >= 500.0), driven
    left = np.count_nonzero(~on[-1, after])
    if left < 0.5 * after.size:
        queued = after[on[-1, after]]
        front = road['x'][-1, stuck]
        ahead = front[None, :] - road['x'][-1, queued][:, None]
        assert np.all(road['vx'][-1, queued] == 0.0), road['vx'][-1, queued]
        assert np.all(((ahead > 0.0) & (ahead < 100.0)).any(axis=1)), (queued, ahead)


def _hand_cav(launch, tmp_path, name, *params):
    """A CAV started by hand in the run's domain (the ``vehicle`` executable)."""
    args = [exe('tf_vehicle', 'vehicle'), '--ros-args', '-p', 'scenario:=motorway_onramp',
            '-p', 'family:=authors2019+passing']
    for p in params:
        args += ['-p', p]
    log = open(tmp_path / f'{name}.log', 'w')
    return subprocess.Popen(args, stdout=log, stderr=subprocess.STDOUT,
                            env=node_env(launch.domain), start_new_session=True)


def test_a_cav_started_by_hand_waits_at_its_entry_drives_and_leaves(launch, tmp_path):
    """It asks to enter at the on-ramp, joins its queue, enters as the next vehicle id,
    drives (the world awaits its commands like any other's) and exits 0 when it has
    left the road; one that asks for an entry the road does not have is told why and
    exits 1; the run goes on and finishes."""
    npz = tmp_path / 'road.npz'
    # started first: they wait for the world's service, then ask
    cav = _hand_cav(launch, tmp_path, 'cav', 'entry:=ramp1', 'desired_speed:=33.0')
    bad = _hand_cav(launch, tmp_path, 'bad', 'entry:=ramp7')
    p = launch.start('--scenario', 'motorway_onramp', '--steps', '1800', '--seed', '2',
                     '--upstream', '0:1500,60:1500,61:0', '--ramp', '0', '--dump-npz',
                     str(npz))
    assert bad.wait(timeout=60) == 1
    assert cav.wait(timeout=150) == 0, (tmp_path / 'cav.log').read_text()
    out, _ = p.communicate(timeout=120)
    assert p.returncode == 0, out
    said = (tmp_path / 'cav.log').read_text()
    entered = re.search(r'entered the road at ramp1 as vehicle (\d+) at step (\d+)', said)
    left = re.search(r'vehicle (\d+) left the road at step (\d+): done', said)
    assert entered and left and entered[1] == left[1], said
    vid, step_in, step_out = int(entered[1]), int(entered[2]), int(left[2])
    assert "entry='ramp7' is invalid: accepted are upstream, ramp1" in (
        tmp_path / 'bad.log').read_text()
    world = launch.log('world')
    assert f'entered as vehicle {vid}' in world and 'fallback 0,' in world
    road = np.load(npz)
    on = np.flatnonzero(~np.isnan(road['x'][:, vid]))
    assert (on[0], on[-1]) == (step_in, step_out - 1)         # on the road, then gone
    assert road['x'][step_in, vid] > 1900 and road['y'][step_in, vid] < 0  # on the ramp
    assert road['x'][step_out - 1, vid] > 3900
