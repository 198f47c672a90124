"""A recorded distributed run replays to the live metrics and to the batch engine (issue 4)."""

from __future__ import annotations

import csv
import json
import subprocess
import sys

import pytest

from tf_core.engine import run
from tf_core.params import load_scenario
from tf_metrics import bag_io

pytestmark = pytest.mark.e2e


def test_recorded_150_vehicle_run_replays_to_the_live_metrics(launch, tmp_path):
    bag = tmp_path / 'bags' / 'run'
    result = tmp_path / 'result.csv'
    proc = launch('--vehicles', '150', '--steps', '300', '--seed', '3', '--record', str(bag),
                  '--result', str(result), timeout=240)
    assert proc.returncode == 0, proc.stdout
    live = next(csv.DictReader(result.open()))
    assert live['complete'] == 'True' and live['gap_steps'] == '0', live
    replay = subprocess.run([sys.executable, '-m', 'tf_metrics.replay', str(bag), '--check',
                             '--json'], capture_output=True, text=True, timeout=120)
    assert replay.returncode == 0, replay.stdout + replay.stderr
    got = json.loads(replay.stdout)
    assert got['complete'] and got['recorded_steps'] == 301 and got['metrics_equal']
    for key in ('flow_veh_h', 'space_mean_flow_veh_h', 'mean_speed_m_s', 'density_veh_km'):
        assert got[key] == float(live[key]), key
    for key in ('detector_crossings', 'crashes', 'road_exits'):
        assert got[key] == int(live[key]), key
    ref = run(load_scenario('nominal_nudging', measurement={'steps': 300, 'window': 300}),
              150, 3)
    assert got['flow_veh_h'] == ref.flow_veh_h
    assert got['detector_crossings'] == ref.detector_crossings
    # --record makes the recorder wait until it has matched every writer: each vehicle's
    # commands, the Metrics and the markers are there (best-effort commands can still be
    # dropped by a loaded recorder: 424 of 45000 once, measured in the full test run)
    with bag_io.BagReader(bag) as b:
        topics = b.info().topics
        ids = {m.vehicle_id for _, _, m in b.messages([bag_io.COMMANDS])}
    assert ids == set(range(150))
    assert topics[bag_io.METRICS][1] == 3           # publish_every 100: 100, 200, final
    assert topics[bag_io.MARKERS][1] > 0


def test_record_refuses_an_existing_bag_path(launch, tmp_path):
    proc = launch('--vehicles', '4', '--steps', '5', '--record', str(tmp_path), timeout=60)
    assert proc.returncode == 2
    assert 'accepted is a path that does not exist yet' in proc.stdout
