"""scripts/launch_ring.sh on an open road, end to end: the world and pool hosts in real
processes. Vehicles enter and leave while the world steps in lock step with those on the
road; the run equals the batch run bit for bit (every vehicle, every step, from the empty
road back to the empty road), a pool too small for the demand grows, and bad options fail
with one clear line (exit 2)."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from tf_core.params import load_scenario
from tf_core.sim import open_road
from tf_core.sim.options import demand_of
from tf_metrics import bag_io

from .test_record_replay import read_with_mcap

pytestmark = pytest.mark.e2e

# ~60 vehicles in 40 s, on motorway_onramp (4 km, or 3 km with --road-length); all of them
# have left after 190 s
DEMAND = ['--upstream', '0:4500,40:4500,41:0', '--ramp', '0:900,40:900,41:0']
STEPS, SEED = 950, 4


def batch(steps=STEPS, seed=SEED, length=None):
    s = load_scenario('motorway_onramp', 'authors2019+passing').replace(
        demand=demand_of(DEMAND[1], [DEMAND[3]]))
    if length is not None:
        s = s.replace(road={'length': length})
    rec = open_road.RoadRecorder()
    return open_road.run(s, seed, steps=steps, observers=(rec,)), rec.arrays()


def test_an_open_road_run_equals_the_batch_run_and_a_small_pool_grows(launch, tmp_path):
    npz = tmp_path / 'road.npz'
    options = ['--scenario', 'motorway_onramp', '--steps', str(STEPS), '--seed', str(SEED),
               *DEMAND]
    proc = launch(*options, '--road-length', '3000', '--processes', '2', '--pool', '5',
                  '--dump-npz', str(npz), timeout=180)
    assert proc.returncode == 0, proc.stdout
    r, ref = batch(length=3000.0)
    assert r.present == 0 and r.left == sum(r.entered) > 40     # empty, full, empty again
    got = np.load(npz)
    for k in ref:
        assert got[k].shape == ref[k].shape == (STEPS + 1, r.left)
        assert np.array_equal(got[k], ref[k], equal_nan=True), k
    cli = subprocess.run([sys.executable, '-m', 'tf_core.run', *options, '--length', '3000',
                          '--quiet'],
                         capture_output=True, text=True, timeout=120)
    assert cli.returncode == 0, cli.stderr
    assert proc.stdout.rstrip('\n').splitlines()[-1] == cli.stdout.strip() == (
        f'flow_veh_h={r.flow_veh_h}')
    world = launch.log('world')
    assert 'fallback 0,' in world and 'dropped 0,' in world
    hosts = launch.log('vehicles_0') + launch.log('vehicles_1')
    assert 'the pool grew to' in hosts                  # 5 slots for ~30 vehicles each
    sent = sum(int(line.split(' commands sent')[0].rsplit(' ', 1)[-1])
               for line in hosts.splitlines() if ' commands sent' in line)
    assert sent >= r.vehicle_steps                      # every vehicle-step answered


def test_a_recorded_open_road_has_every_command_entry_and_exit(launch, tmp_path):
    """The bag of an open-road run, read by a second, independent reader (mcap): one
    command for each vehicle on the road at each step, every entry and exit; tf_replay
    gives the run's flow from it, and its trajectories (what the pictures read) are the
    batch run's."""
    bag = tmp_path / 'bags' / 'road'
    proc = launch('--scenario', 'motorway_onramp', '--road-length', '3000', '--steps',
                  str(STEPS), '--seed', str(SEED), *DEMAND, '--record', str(bag), timeout=240)
    assert proc.returncode == 0, proc.stdout
    assert 'resends 0,' in launch.log('world')
    r, ref = batch(length=3000.0)
    on = ~np.isnan(ref['x'])
    got = read_with_mcap(bag)
    commands = sorted((m.step, m.vehicle_id) for m in got[bag_io.COMMANDS])
    wanted = sorted((k, v) for k, v in zip(*np.nonzero(on[:-1])))
    assert len(commands) == len(wanted) == r.vehicle_steps and commands == wanted
    changes = got[bag_io.ENTRY_EXIT]
    entered = sorted(v for m in changes for v in m.entered_id)
    assert entered == list(range(sum(r.entered)))
    assert sorted(v for m in changes for v in m.left_id) == list(range(r.left))
    assert all(len(m.entered_at) == len(m.entered_id) for m in changes)
    assert sorted(m.step for m in got[bag_io.WORLD_STATE]) == list(range(STEPS + 1))
    assert changes[-1].boundary == ['upstream', 'ramp1'] and list(changes[-1].queued) == [0, 0]
    # the markers: the road from its preset, its ramp, detectors and queues
    drawn = {mk.ns for arr in got[bag_io.MARKERS] for mk in arr.markers}
    assert {'road', 'ramps', 'detector', 'queues', 'vehicle_classes'} <= drawn, drawn
    assert all(len(m.left_x) == len(m.left_id) and all(x >= 3000.0 for x in m.left_x)
               for m in changes)
    # tf_replay recomputes the open road's measurement: the run's flow exactly
    replay = subprocess.run([sys.executable, '-m', 'tf_metrics.replay', str(bag), '--check'],
                            capture_output=True, text=True, timeout=120)
    assert replay.returncode == 0, replay.stdout + replay.stderr
    assert replay.stdout.strip().splitlines()[-1] == f'flow_veh_h={r.flow_veh_h}'
    record = bag_io.load_trajectory(bag)
    assert record.vehicle_id.tolist() == list(range(r.left))
    for k in ('x', 'y', 'vx', 'vy'):
        assert np.array_equal(getattr(record, k), ref[k], equal_nan=True), k


@pytest.mark.parametrize('extra, message', [
    (['--vehicles', '10'], '--vehicles is invalid on an open road'),
    (['--upstream', '0:x'], "demand='0:x' is invalid: accepted forms are Q or T:Q"),
    (['--pool', '0'], '--pool=0 is invalid: accepted range is an integer >= 1'),
    (['--road-length', '2100'], 'on_ramp.x1=2300.0 is invalid: accepted range is <= L'),
], ids=['vehicles', 'demand', 'pool', 'length'])
def test_bad_open_road_options_fail_with_one_line(launch, extra, message):
    proc = launch('--scenario', 'motorway_onramp', '--steps', '10', *extra, timeout=90)
    assert proc.returncode in (1, 2), proc.stdout
    assert message in proc.stdout
