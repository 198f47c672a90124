"""Faults on an open road, end to end (scripts/launch_ring.sh, real processes): a vehicle
host SIGKILLed while vehicles enter. The world drops its vehicles from the barrier (rule 4
of tf_world/lockstep.py), marks its pool lost and gives the entering vehicles to the live
pool; the dead host's vehicles brake to a stop and stay, obstacles that the others pass,
and the run finishes."""

from __future__ import annotations

import os
import re
import signal

import numpy as np
import pytest

from .conftest import barrier_params, log_ids, wait_for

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
    # the vehicles that entered after the loss were all driven (none dropped), and most
    # of them passed the stopped ones and left the road
    after = np.flatnonzero(entry > loss + 1)
    assert after.size >= 5 and not dead & set(after.tolist())
    assert np.count_nonzero(~on[-1, after]) >= 0.5 * after.size, (after, ends)
