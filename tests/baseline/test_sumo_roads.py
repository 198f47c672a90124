"""Our open roads in SUMO's lanes (baseline/roads.py) and the bottleneck study's analysis
(studies/bottleneck.py): the lane counts of each road, the network netconvert builds, a
short SUMO run measured by our detectors, and the breakdown, capacity and discharge of a
measurement made by hand. SUMO runs are skipped, with the reason, without SUMO."""

from __future__ import annotations

import numpy as np
import pytest

from tf_core.baseline import SumoMissing, require_sumo
from tf_core.baseline.models import model_by_name
from tf_core.baseline.roads import Section, build_network, lanes_at, run_sumo_road, sections
from tf_core.params import load_scenario
from tf_core.sim.road_measure import RoadMeasure
from tf_core.studies import bottleneck as bn

try:
    SUMO, MISSING = require_sumo(), ''
except SumoMissing as err:
    SUMO, MISSING = None, str(err)
needs_sumo = pytest.mark.skipif(SUMO is None, reason=MISSING)


def test_lanes_follow_the_width():
    assert [lanes_at(w) for w in (10.2, 11.9, 13.6, 6.8, 8.5, 8.6)] == [3, 3, 4, 2, 2, 3]
    onramp = sections(load_scenario('motorway_onramp'))
    assert onramp == [Section(0.0, 2000.0, 3, False), Section(2000.0, 2325.0, 3, True),
                      Section(2325.0, 4000.0, 3, False)]
    drop = sections(load_scenario('motorway_lanedrop'))
    assert [(s.start, s.end, s.lanes) for s in drop] == [(0.0, 2075.0, 3),
                                                         (2075.0, 4000.0, 2)]
    # 1.7 m more is no lane; 3.4 m more a fourth one, between the tapers' midpoints
    assert [s.lanes for s in sections(load_scenario('motorway_onramp_widened'))] == [3] * 3
    wide = sections(bn.scenario(bn.Case('w', 'motorway_onramp', 3.4), (1000.0, 1000.0), 5.0))
    assert [(s.start, s.end, s.lanes, s.merge) for s in wide] == [
        (0.0, 1950.0, 3, False), (1950.0, 2000.0, 4, False), (2000.0, 2325.0, 4, True),
        (2325.0, 2450.0, 4, False), (2450.0, 4000.0, 3, False)]
    fed = sections(load_scenario('motorway_onramp'), feed='random_free')
    assert fed[0] == Section(0.0, 1000.0, 3, False)


@needs_sumo
def test_network_of_the_on_ramp(tmp_path):
    import sumolib
    net = sumolib.net.readNet(build_network(load_scenario('motorway_onramp'), str(tmp_path),
                                            SUMO.netconvert))
    lanes = {e.getID(): len(e.getLanes()) for e in net.getEdges()}
    assert lanes == {'e0': 3, 'e1': 4, 'e2': 3, 'ramp0': 1}
    assert net.getEdge('e1').getLength() == pytest.approx(325.0)
    # through lanes continue, the acceleration lane (lane 0 of e1) ends
    merge = net.getEdge('e1')
    assert merge.getLanes()[0].getOutgoing() == []
    assert [c.getToLane().getIndex() for lane in merge.getLanes()[1:]
            for c in lane.getOutgoing()] == [0, 1, 2]
    [ramp] = net.getEdge('ramp0').getLanes()[0].getOutgoing()
    assert (ramp.getToLane().getEdge().getID(), ramp.getToLane().getIndex()) == ('e1', 0)


@needs_sumo
def test_short_sumo_run_of_the_on_ramp():
    """Our arrivals, SUMO's lanes, our detectors: vehicles conserved, no collision, the
    ramp's vehicles merge, flows measured downstream."""
    s = load_scenario('motorway_onramp', demand={'upstream': [[0, 3000]],
                                                 'ramps': [[[0, 800]]]},
                      measurement={'steps': 1500, 'window': 1500})
    r = run_sumo_road(s, model_by_name('sumo_krauss_tau1.0'), 1)
    assert sum(r.arrived) == r.left + r.present + sum(r.queued)
    assert r.crashes == 0 and r.entered[1] > 20 and r.left > 100
    down = list(r.measure.detector_x).index(3000.0)
    assert r.measure.count[down].sum() > 100


def _measure(speed_up, flow_down, entries):
    s = bn.scenario(bn.CASES[0], (1000.0, 1000.0), 20.0)
    m = RoadMeasure(s, 6000, 2)
    up, down = list(m.detector_x).index(bn.UPSTREAM_X), list(m.detector_x).index(
        bn.DOWNSTREAM_X)
    m.count[down] = np.round(np.asarray(flow_down) * 60.0 / 3600.0).astype(int)
    m.count[up] = 10
    m.speed_sum[up] = 10 * np.asarray(speed_up)
    m.slowness_sum[up] = 10 / np.asarray(speed_up)
    m.entries[0] = np.round(np.asarray(entries) * 60.0 / 3600.0).astype(int)
    return m


def test_breakdown_capacity_and_discharge_by_hand():
    """20 one-minute intervals: 30 m/s upstream until minute 12, then 12 m/s; downstream
    6000 veh/h rising to 9000 at minutes 7-11, then 7200: the capacity is the best 5-minute
    flow before the breakdown (9000), the discharge 7200, a 20 % drop."""
    speed = [30.0] * 12 + [12.0] * 8
    flow = [6000.0] * 7 + [9000.0] * 5 + [7200.0] * 8
    out = bn.analyse(_measure(speed, flow, [7200.0] * 20), 0.2)
    assert out['breakdown_min'] == 12.0 and out['free_speed_m_s'] == pytest.approx(30.0)
    assert out['capacity_veh_h'] == pytest.approx(9000.0)
    assert out['discharge_veh_h'] == pytest.approx(7200.0)
    assert out['capacity_drop_pct'] == pytest.approx(20.0)
    assert out['entry_max_veh_h'] == pytest.approx(7200.0)
    # no breakdown: the capacity is the best of the run, no discharge
    calm = bn.analyse(_measure([30.0] * 20, flow, [7200.0] * 20), 0.2)
    assert np.isnan(calm['breakdown_min']) and np.isnan(calm['discharge_veh_h'])
    assert calm['capacity_veh_h'] == pytest.approx(9000.0)     # minutes 7-11
