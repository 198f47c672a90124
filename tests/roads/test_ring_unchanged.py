"""The ring stays what it was, bit for bit, now that roads are data: the trajectories of a
few short ring runs (every safety mode, both families, the widened road, an imperfect
radio, passing with incidents and with the lane-drop block) hash to the values stored here,
which the code before open roads existed gave on this machine."""

from __future__ import annotations

import hashlib

import numpy as np
import pytest

from tf_core.params import Incident, lane_drop, load_scenario
from tf_core.sim.engine import run

STEPS = 300
# (scenario, family, safety, extra scenario fields, n): sha256 of the recorded x, y, vx,
# vy, fx, fy (sorted by name), first 16 hex digits; flow (veh/h) and the safety counts.
CASES = [
    (('nominal_nudging', 'paper', 'filter', {}, 60), 'b9b01bbbf379f1a3', 4320.0),
    (('nominal_nudging', 'paper', 'none', {}, 100), 'fbf636cd0498478c', 6060.0),
    (('nominal_nudging', 'paper', 'layer', {}, 80), 'ed5826e28ee97723', 4560.0),
    (('moderate_nudging', 'authors2019', 'filter', {}, 150), 'd54f609099449b7d', 10860.0),
    (('nominal_widened', 'authors2019', 'filter', {}, 150), 'b475980e99b1bc61', 12540.0),
    (('nominal_nudging', 'authors2019', 'filter',
      {'radio': {'loss': 0.3, 'latency': 1}}, 100), 'd9e257c648ff3591', 7980.0),
    (('nominal_nudging', 'authors2019+passing', 'filter',
      {'incidents': [Incident(step=50, vehicles=(0, 3))]}, 120), '297a42dae5857e35', 7260.0),
    (('nominal_nudging', 'authors2019+passing', 'filter', {'lane_drop': True}, 100),
     '13ae253c1307c177', 5760.0),
]


def trajectory_hash(trajectory: dict[str, np.ndarray]) -> str:
    h = hashlib.sha256()
    for key in sorted(trajectory):
        h.update(key.encode())
        h.update(np.ascontiguousarray(trajectory[key]).tobytes())
    return h.hexdigest()[:16]


@pytest.mark.parametrize('case, digest, flow', CASES, ids=lambda c: str(c)[:40])
def test_ring_runs_bit_for_bit(case, digest, flow):
    scenario, family, safety, extra, n = case
    extra = dict(extra)
    if extra.pop('lane_drop', False):
        extra['obstacles'] = (lane_drop(load_scenario(scenario, family).road),)
    s = load_scenario(scenario, family, strategy={'safety': safety}, **extra)
    r = run(s, n, seed=1, steps=STEPS, record=True)
    assert trajectory_hash(r.trajectory) == digest
    assert (r.flow_veh_h, r.crashes, r.road_exits, r.unsafe_pairs) == (flow, 0, 0, 0)
