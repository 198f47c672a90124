"""scripts/launch_ring.sh end to end: real world, metrics and vehicle-host processes.

A distributed run reproduces the batch engine's trajectories bit for bit (every vehicle,
every step; the paper and authors2019 families; with incidents and the lane-drop block) and
its flow exactly (the same detector crossings); bad parameters, duplicate and unknown
vehicle ids fail with clear errors; SIGTERM or SIGINT stops every process it started.
"""

from __future__ import annotations

import csv
import os
import re
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from tf_core.params import lane_drop, load_scenario, parse_incident
from tf_core.sim.engine import run

from proc_util import default_sigint

from .conftest import ROOT, processes_of

pytestmark = pytest.mark.e2e


def last_line(proc: subprocess.CompletedProcess) -> str:
    return proc.stdout.rstrip('\n').splitlines()[-1]


def read_row(path) -> dict:
    with open(path, newline='') as fh:
        return next(csv.DictReader(fh))


def _launched_as_batch(launch, tmp_path, options):
    """launch_ring.sh with ``options`` on 2 hosts, writing its trajectories and its FD point;
    it ends 0 and its last line is python -m tf_core.run's with the same options. Returns
    (the script's completed process, the .npz path, the point's CSV path)."""
    npz, result = tmp_path / 'traj.npz', tmp_path / 'point.csv'
    proc = launch(*options, '--processes', '2', '--dump-npz', str(npz), '--result',
                  str(result))
    assert proc.returncode == 0, proc.stdout
    batch = subprocess.run([sys.executable, '-m', 'tf_core.run', *options, '--quiet'],
                           capture_output=True, text=True, timeout=120)
    assert batch.returncode == 0, batch.stderr
    assert last_line(proc) == last_line(batch)
    return proc, npz, result


@pytest.mark.parametrize('family, steps', [('paper', 300), ('authors2019', 100)])
def test_distributed_run_equals_the_batch_engine_bit_for_bit(launch, tmp_path, family, steps):
    n, seed = 40, 3
    npz, result = tmp_path / 'traj.npz', tmp_path / 'point.csv'
    proc = launch('--vehicles', str(n), '--steps', str(steps), '--seed', str(seed),
                  '--processes', '3', '--scenario', 'nominal_nudging', '--family', family,
                  '--dump-npz', str(npz), '--result', str(result))
    assert proc.returncode == 0, proc.stdout
    ref = run(load_scenario('nominal_nudging', family), n, seed, steps=steps, record=True)
    got = np.load(npz)
    for k in ('x', 'y', 'vx', 'vy', 'fx', 'fy'):
        assert got[k].shape == (steps + 1, n)
        assert np.array_equal(got[k], ref.trajectory[k], equal_nan=True), k
    assert last_line(proc) == f'flow_veh_h={ref.flow_veh_h!r}'
    row = read_row(result)
    assert int(row['detector_crossings']) == ref.detector_crossings
    assert float(row['mean_speed_m_s']) == ref.mean_speed_m_s
    # the CAVs' filters report what they did: the batch engine's two counts
    assert float(row['filter_changed_share']) == ref.filter_changed_share > 0
    assert int(row['unsafe_pairs']) == ref.unsafe_pairs
    assert (row['fallback_commands'], row['rejected_commands'], row['late_commands'],
            row['frame_resends'], row['gap_steps']) == ('0', '0', '0', '0', '0')


def test_mixed_traffic_gives_the_batch_run_bit_for_bit(launch, tmp_path):
    """Human drivers (the world drives them), trucks and an emergency vehicle: the hosts
    run CAV nodes for the CAVs' ids only, the world waits for those, and the run is the
    batch run's (trajectories, last line, the filter's counts)."""
    n, steps, seed, family = 40, 200, 4, 'authors2019+passing'
    options = ['--vehicles', str(n), '--steps', str(steps), '--seed', str(seed),
               '--family', family, '--cav-share', '0.7', '--truck-share', '0.1',
               '--emergency', '1']
    proc, npz, result = _launched_as_batch(launch, tmp_path, options)
    sc = load_scenario('nominal_nudging', family,
                       traffic={'cav_share': 0.7, 'truck_share': 0.1, 'emergency': 1})
    ref = run(sc, n, seed, steps=steps, record=True)
    got = np.load(npz)
    for k in ('x', 'y', 'vx', 'vy', 'fx', 'fy'):
        assert np.array_equal(got[k], ref.trajectory[k], equal_nan=True), k
    row = read_row(result)
    assert float(row['filter_changed_share']) == ref.filter_changed_share
    assert int(row['unsafe_pairs']) == ref.unsafe_pairs
    assert 'mixed traffic: 28 CAVs, 12 human drivers' in proc.stdout
    world = launch.log('world')
    assert 'all 28 vehicles answered step 0' in world
    assert (f'crashes caused by a CAV {ref.crashes_by_cav}, by a human '
            f'{ref.crashes_by_human} (28 CAVs, 12 humans)') in world


@pytest.mark.parametrize('stops', [['--incident', '150:0', '--incident', '200:3,7'],
                                   ['--lane-drop', '--incident', '150:0']],
                         ids=['incidents', 'lane-drop'])
def test_incidents_give_the_batch_run_bit_for_bit(launch, tmp_path, stops):
    """The world applies the incidents as engine.run does; the lane-drop block is vehicle n
    of every frame, without a node; the same last line as python -m tf_core.run."""
    n, steps, seed, family = 40, 300, 2, 'authors2019+passing'
    options = ['--vehicles', str(n), '--steps', str(steps), '--seed', str(seed),
               '--family', family, *stops]
    proc, npz, result = _launched_as_batch(launch, tmp_path, options)
    base = load_scenario('nominal_nudging', family)
    sc = base.replace(incidents=[parse_incident(v) for v, o in zip(stops[1:], stops)
                                 if o == '--incident'],
                      obstacles=[lane_drop(base.road)] if '--lane-drop' in stops else [])
    ref = run(sc, n, seed, steps=steps, record=True)
    got = np.load(npz)
    blocks = len(sc.obstacles)
    for k in ('x', 'y', 'vx', 'vy', 'fx', 'fy'):
        assert got[k].shape == (steps + 1, n + blocks)
        assert np.array_equal(got[k], ref.trajectory[k], equal_nan=True), k
    assert got['vx'][-1, 0] == 0.0 and ref.flow_veh_h > 0
    row = read_row(result)
    assert int(row['n']) == n and float(row['density_veh_km']) == ref.density_veh_km
    assert float(row['filter_changed_share']) == ref.filter_changed_share
    assert int(row['unsafe_pairs']) == ref.unsafe_pairs
    assert (row['fallback_commands'], row['frame_resends']) == ('0', '0')
    assert f'all {n} vehicles answered step 0' in launch.log('world')


def test_a_150_vehicle_ring_end_to_end(launch):
    ref = run(load_scenario('no_nudging', strategy={'safety': 'none'}), 150, 4,
              steps=200)
    proc = launch('--vehicles', '150', '--scenario', 'no_nudging', '--raw-strategy',
                  '--steps', '200', '--seed', '4', '--processes', '2', timeout=180)
    assert proc.returncode == 0, proc.stdout
    assert last_line(proc) == f'flow_veh_h={ref.flow_veh_h!r}'
    assert 'all 150 vehicles answered step 0' in launch.log('world')


@pytest.mark.parametrize('args, message', [
    (['--scenario', 'nope'], "scenario='nope' is invalid: accepted are no_nudging"),
    (['--vehicles', '2000'], 'vehicles=2000 is invalid: accepted range is [1, '),
    (['--family', 'other'], "family='other' is invalid: accepted are "),
])
def test_bad_parameters_fail_with_a_clear_error(launch, args, message):
    proc = launch('--steps', '50', '--processes', '1', *args, timeout=60)
    assert proc.returncode == 1, proc.stdout
    assert message in launch.log('world')
    assert 'world exited with status 2' in proc.stdout or 'status 2' in proc.stdout


def test_duplicate_vehicle_ids_across_hosts_are_detected(launch):
    proc = launch('--vehicles', '6', '--steps', '5000', '--processes', '2',
                  '--extra-vehicle', '2', timeout=60)
    assert proc.returncode == 1, proc.stdout
    world = launch.log('world')
    # found in the graph (two writers of nodes named /cav_002) or by the commands' senders
    assert ('duplicate vehicle id 2: two command writers of nodes named /cav_002' in world
            or "duplicate vehicle id 2: commanded by '/cav_002@" in world), world
    assert 'world exited with status 1' in proc.stdout


def test_a_vehicle_id_the_world_does_not_know_is_an_error(launch):
    proc = launch('--vehicles', '6', '--steps', '5000', '--processes', '1',
                  '--extra-vehicle', '99', timeout=60)
    assert proc.returncode == 1, proc.stdout
    # it joins the running world at some step and cannot answer it
    assert re.search(r"vehicle_id=99 is not in the world's BeaconFrame of step \d+ "
                     r"\(6 vehicles, ids 0\.\.5\)", launch.log('vehicle_99'))
    assert 'vehicle_99 exited with status 1' in proc.stdout


@pytest.mark.parametrize('args, message', [
    (['--processes', '0'], '--processes=0 is invalid: accepted range is an integer in [1, '),
    (['--vehicles', 'many'], '--vehicles=many is invalid'),
    (['--v2v-reliability', 'tcp'], '--v2v-reliability=tcp is invalid'),
    (['--bogus'], "unknown option '--bogus'"),
])
def test_bad_options(launch, args, message):
    proc = launch(*args, timeout=30)
    assert proc.returncode == 2 and message in proc.stdout


def test_help(launch):
    proc = subprocess.run([launch.args()[0], '--help'], capture_output=True, text=True)
    assert proc.returncode == 0 and '--vehicles N' in proc.stdout
    assert '--raw-strategy' in proc.stdout and '--result FILE' in proc.stdout
    assert '--incident STEP:ID[,ID...]' in proc.stdout and '--lane-drop' in proc.stdout


@pytest.mark.parametrize('sig, status', [(signal.SIGTERM, 143), (signal.SIGINT, 130)])
def test_a_signal_stops_every_process(launch, sig, status):
    p = subprocess.Popen(launch.args('--vehicles', '20', '--steps', '100000'),
                         stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                         preexec_fn=default_sigint)
    t_end = time.monotonic() + 60
    while 'answered step 0' not in launch.log('world') and time.monotonic() < t_end:
        time.sleep(0.2)
    assert 'answered step 0' in launch.log('world')
    assert len(processes_of(launch.log_dir)) >= 4          # world, metrics, 2 hosts
    p.send_signal(sig)
    out, _ = p.communicate(timeout=60)
    assert p.returncode == status, out
    assert f'{sig.name[3:]}: stopping all nodes' in out
    assert processes_of(launch.log_dir) == []


def test_uses_ros2_run_when_ros2_is_on_path(launch, tmp_path):
    """With a `ros2` on PATH the nodes are started as `ros2 run <pkg> <exe>` (a shim that
    needs no ros2cli: it logs its arguments and runs the installed executable)."""
    shim = tmp_path / 'bin' / 'ros2'
    shim.parent.mkdir()
    calls = tmp_path / 'ros2_calls.txt'
    shim.write_text('#!/bin/bash\n'
                    f'echo "$1 $2 $3" >> {calls}\n'
                    '[ "$1" = run ] || exit 64\n'
                    f'exec {ROOT}/ros2_ws/install/$2/lib/$2/$3 "${{@:4}}"\n')
    shim.chmod(0o755)
    env = dict(os.environ, PATH=f'{shim.parent}:{os.environ["PATH"]}')
    proc = subprocess.run(launch.args('--vehicles', '8', '--steps', '60'), env=env,
                          stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                          timeout=60)
    assert proc.returncode == 0, proc.stdout
    assert last_line(proc).startswith('flow_veh_h=')
    assert sorted(calls.read_text().splitlines()) == [
        'run tf_metrics markers_node', 'run tf_metrics metrics', 'run tf_vehicle vehicle_host',
        'run tf_vehicle vehicle_host', 'run tf_world world']
