"""The SUMO baseline: the ring network, short SUMO runs, and the pure parts of the sweep.

The SUMO runs are skipped, with the reason, where SUMO is not installed; the pure parts
(placement, collision counting, the grid plan, the lateral spread) always run.
"""

from __future__ import annotations

import csv
import dataclasses
import os
import sys
import tempfile

import numpy as np
import pytest

from tf_core.baseline import SumoMissing, require_sumo
from tf_core.baseline.lateral import lateral_spread
from tf_core.baseline.models import CLAIM2, MODELS, ONE_LANE, RingNetwork, model_by_name
from tf_core.baseline.network import EDGES, build_network, edge_offsets
from tf_core.baseline.sumo_run import (EDGE_CLEARANCE, PLACEMENT_GAP, clear_edge_ends,
                                       collision_onsets, initial_vehicles, run_sumo)
from tf_core.baseline.sweep import Plan, main, next_points
from tf_core.params import Traffic

try:
    SUMO, MISSING = require_sumo(), ''
except SumoMissing as err:
    SUMO, MISSING = None, str(err)
needs_sumo = pytest.mark.skipif(SUMO is None, reason=MISSING)
LANES = model_by_name('sumo_krauss_tau1.0')
SUBLANE = model_by_name('sumo_sublane_tau0.65')


def _lanes(net_path):
    import sumolib
    net = sumolib.net.readNet(net_path)
    return net, {e.getID(): e.getLanes() for e in net.getEdges()}


@needs_sumo
def test_network_is_a_1000_m_ring_of_three_3_4_m_lanes(tmp_path):
    net, lanes = _lanes(build_network(RingNetwork(), str(tmp_path), SUMO.netconvert))
    assert sorted(lanes) == sorted(EDGES)
    assert sum(net.getEdge(e).getLength() for e in EDGES) == pytest.approx(1000.0)
    for edge, own in lanes.items():
        assert [round(lane.getWidth(), 6) for lane in own] == [3.4, 3.4, 3.4]
        # Lane k continues as lane k on the other edge: a closed ring per lane.
        for k, lane in enumerate(own):
            [conn] = lane.getOutgoing()
            assert conn.getToLane().getIndex() == k
            assert conn.getToLane().getEdge().getID() != edge


@needs_sumo
def test_closed_stretch_disallows_the_right_lane_only(tmp_path):
    """A lane closure over [0, 250) m: its own edge, lane 0 closed to every class, the
    ring still 1000 m long and every lane continuing onto the next edge."""
    ring = RingNetwork(closed=(0.0, 250.0))
    net, lanes = _lanes(build_network(ring, str(tmp_path), SUMO.netconvert))
    assert edge_offsets(ring) == {'a': 0.0, 'b': 250.0, 'c': 500.0}
    assert sum(e.getLength() for e in net.getEdges()) == pytest.approx(1000.0)
    closed = lanes['a'][0]
    assert not closed.allows('passenger')
    assert all(lane.allows('passenger') for e, own in lanes.items() for lane in own
               if lane is not closed)


@needs_sumo
def test_stopped_vehicle_stays_and_nobody_uses_the_closed_lane():
    """SUMO's vehicle v0 told to stop at step 50 is at rest at the end, and on a ring with
    the right lane closed none is on it at the end, yet traffic flows past."""
    import libsumo
    from tf_core.baseline.sumo_run import _simulate, routes_xml, sumo_options
    from tf_core.params import Incident
    model = dataclasses.replace(LANES, ring=RingNetwork(closed=(0.0, 250.0)))
    state = initial_vehicles(model, 60, 2)
    assert not np.any((state.y < LANES.ring.lane_width)
                      & (np.mod(state.x + 0.5 * state.length, 1000.0) < 250.0 + 2.6))
    r = run_sumo(model, 60, 2, steps=400, window=200, incidents=(Incident(50, (0,)),))
    assert r.vehicles == 60 and r.crashes == 0 and r.detector_crossings > 0
    with tempfile.TemporaryDirectory() as folder:
        net = build_network(model.ring, folder, SUMO.netconvert)
        routes = os.path.join(folder, 'r.rou.xml')
        with open(routes, 'w') as fh:
            fh.write(routes_xml(model, state, 400, 0.2))
        libsumo.start(sumo_options(model, net, routes, os.path.join(folder, 'c.xml'), 2,
                                   0.2))
        try:
            _simulate(libsumo, model, state, 300, 100, (Incident(50, (0,)),))
            assert libsumo.vehicle.getSpeed('v0') == 0.0
            lanes = {libsumo.vehicle.getLaneID(f'v{i}') for i in range(60)}
            assert 'a_0' not in lanes
        finally:
            libsumo.close()


@needs_sumo
def test_sublane_network_is_one_10_2_m_lane(tmp_path):
    net, lanes = _lanes(build_network(ONE_LANE, str(tmp_path), SUMO.netconvert))
    assert {e: [round(lane.getWidth(), 6) for lane in own] for e, own in lanes.items()} == {
        'a': [10.2], 'b': [10.2]}
    assert sum(net.getEdge(e).getLength() for e in EDGES) == pytest.approx(1000.0)


@needs_sumo
@pytest.mark.parametrize('model', [LANES, SUBLANE], ids=lambda m: m.name)
def test_short_ring_run_keeps_every_vehicle_and_flows(model):
    n, steps, window = 90, 300, 150
    r = run_sumo(model, n, seed=3, steps=steps, window=window)
    assert r.vehicles == n
    assert r.detector_crossings > 0
    assert r.flow_veh_h == pytest.approx(r.detector_crossings * 3600 / (window * 0.2))
    assert r.density_veh_km == pytest.approx(90.0)
    assert r.crashes == 0
    if model.sublane:
        assert r.lateral_y.shape == (window, n)
        assert np.all((r.lateral_y > 0) & (r.lateral_y < 10.2))
    else:
        assert r.lateral_y is None


@needs_sumo
def test_same_seed_same_run():
    a = run_sumo(LANES, 60, seed=5, steps=200, window=100)
    b = run_sumo(LANES, 60, seed=5, steps=200, window=100)
    assert (a.detector_crossings, a.mean_speed_m_s) == (b.detector_crossings, b.mean_speed_m_s)


@needs_sumo
def test_quick_sweep_writes_the_fd_csvs(tmp_path):
    out = tmp_path / 'baseline'
    rc = main(['--quick', '--models', LANES.name, SUBLANE.name, '--grid', '60', '--steps',
               '200', '--window', '100', '--out', str(out), '--ours', str(tmp_path / 'no')])
    assert rc == 0
    with open(out / 'fd.csv', newline='') as fh:
        rows = list(csv.DictReader(fh))
    assert [(r['scenario'], r['n']) for r in rows] == [(LANES.name, '60'), (SUBLANE.name, '60')]
    assert all(float(r['flow_veh_h']) > 0 for r in rows)
    with open(out / 'fd_summary.csv', newline='') as fh:
        assert [r['scenario'] for r in csv.DictReader(fh)] == [LANES.name, SUBLANE.name]
    with open(out / 'sublane_lateral.csv', newline='') as fh:
        assert len(list(csv.DictReader(fh))) == 1
    assert os.path.getsize(out / 'fd_compare.png') > 0


def test_missing_sumo_is_one_clear_error(monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, 'libsumo', None)
    with pytest.raises(SumoMissing, match='pip install eclipse-sumo'):
        require_sumo()
    assert main(['--quick']) == 2
    assert 'SUMO is not installed' in capsys.readouterr().err


def test_five_models_with_the_issue_names_and_the_human_drivers_check():
    assert list(CLAIM2) == ['sumo_krauss_tau1.0', 'sumo_krauss_tau0.65', 'sumo_idm_tau1.0',
                            'sumo_idm_tau0.65', 'sumo_sublane_tau0.65']
    assert [m.name for m in MODELS] == list(CLAIM2) + ['sumo_idm_human']
    assert [m.sublane for m in MODELS] == [False] * 4 + [True, False]
    # the human driver's IDM (params.Traffic), with the mixed-traffic study's vehicles
    human = MODELS[-1]
    t = Traffic()
    assert (human.car_following, human.tau, human.accel, human.decel, human.min_gap,
            human.family) == ('IDM', t.idm_time_gap, t.idm_accel, t.idm_decel,
                              t.idm_jam_gap, 'authors2019')
    from tf_core.baseline.sumo_run import routes_xml
    assert 'minGap="2.0" accel="0.73" decel="1.67" tau="1.6"' in routes_xml(
        human, initial_vehicles(human, 60, 1), 10, 0.2)


@pytest.mark.parametrize('n', [60, 250, 380])
def test_initial_vehicles_clear_the_edge_ends_and_keep_sumo_gaps(n):
    s = initial_vehicles(LANES, n, seed=2)
    rear = np.mod(s.x - 0.5 * s.length, 1000.0)
    for end in edge_offsets(LANES.ring).values():
        # Ring distance from the edge end to the rear, and from the front to the end.
        after = np.mod(rear - end, 1000.0)
        before = np.mod(end - rear - s.length, 1000.0)
        assert np.all((after >= EDGE_CLEARANCE - 1e-9) & (before >= EDGE_CLEARANCE - 1e-9))
    zone = np.floor(s.y / 3.4)
    for z in range(3):
        x, length = s.x[zone == z], s.length[zone == z]
        order = np.argsort(x)
        gaps = np.mod(np.roll(x[order], -1) - x[order], 1000.0) - 0.5 * (
            length[order] + np.roll(length[order], -1))
        assert gaps.min() >= PLACEMENT_GAP - 1e-9


def test_clear_edge_ends_moves_only_what_it_must():
    # One zone: a vehicle across x = 500, one 1 m behind x = 0, one far from both ends.
    x = np.array([499.0, 999.0, 250.0])
    length = np.array([4.0, 4.0, 4.0])
    out = clear_edge_ends(x, length, np.zeros(3, int), 1000.0, [0.0, 500.0], 2.6)
    assert out[0] == pytest.approx(500.0 + EDGE_CLEARANCE + 2.0)
    assert out[1] == pytest.approx(EDGE_CLEARANCE + 2.0)
    assert out[2] == 250.0


def test_collision_onsets_count_a_lasting_contact_once(tmp_path):
    path = tmp_path / 'collisions.xml'
    path.write_text('<collisions>\n'
                    '<collision time="1.00" collider="v1" victim="v2"/>\n'
                    '<collision time="1.20" collider="v2" victim="v1"/>\n'
                    '<collision time="1.20" collider="v3" victim="v4"/>\n'
                    '<collision time="2.00" collider="v1" victim="v2"/>\n'
                    '</collisions>\n')
    # v1-v2 from 1.0 (lasting into 1.2), v3-v4 at 1.2, v1-v2 again at 2.0.
    assert collision_onsets(str(path), 0.2) == 3
    assert collision_onsets(str(tmp_path / 'none.xml'), 0.2) == 0


def test_plan_grid_then_refine_around_the_peak_then_extend():
    plan = Plan(grid=(50, 100, 150, 200))
    assert next_points({}, plan, lambda n: n <= 380) == [50, 100, 150, 200]
    flows = {50: 5000.0, 100: 8000.0, 150: 7000.0, 200: 6000.0}
    assert next_points(flows, plan, lambda n: n <= 380) == [60, 70, 80, 90, 110, 120, 130,
                                                             140, 250]
    # Past the end nothing fits but 230: the extension takes the largest n that does.
    assert 230 in next_points(flows, plan, lambda n: n <= 230)
    jammed = {**flows, 200: 50.0}
    assert 250 not in next_points(jammed, plan, lambda n: n <= 380)
    assert next_points(flows, Plan(grid=(50,), refine=False, extend=False),
                       lambda n: True) == []


def test_lateral_spread_tells_lanes_from_a_uniform_spread():
    rng = np.random.default_rng(0)
    lanes = np.tile([1.7, 5.1, 8.5], (100, 10)) + rng.uniform(-0.3, 0.3, (100, 30))
    uniform = rng.uniform(0.0, 10.2, (100, 30))
    a, b = lateral_spread(lanes, 10.2, 0.34), lateral_spread(uniform, 10.2, 0.34)
    assert a['near_centre_share'] == 1.0
    assert b['near_centre_share'] == pytest.approx(0.5, abs=0.05)
    assert (a['streams'], b['streams']) == (3, 1)
    assert a['occupied_width_share'] < 0.3 < 0.9 < b['occupied_width_share']
    # Four lanes that are not ours: few samples near our centres, still four streams.
    four = np.tile([1.2, 3.8, 6.4, 9.0], (100, 5)) + rng.uniform(-0.2, 0.2, (100, 20))
    c = lateral_spread(four, 10.2, 0.34)
    assert c['streams'] == 4
    assert c['near_centre_share'] < 0.6
    assert sum(s for _, _, s in a['hist']) == pytest.approx(1.0)
    assert len(a['hist']) == 30
    still = np.tile([1.7, 5.1], (50, 1))
    assert lateral_spread(still, 10.2, 0.34)['mean_vehicle_range_m'] == 0.0
