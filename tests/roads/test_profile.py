"""Roads as data (params.Road, OnRamp, Demand; road/profile.py): the presets, the width
profile and its edges, the exact queries over it, and the validation of every field."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tf_core.params import Demand, OnRamp, ParameterError, Road, load_scenario, road_family, \
    road_names, scenario_names
from tf_core.road.profile import Profile, edge_exit, edge_extreme, widening
from tf_core.sim.boundaries import cumulative_demand, demand_rate


def test_presets_are_open_roads_with_their_family():
    assert road_names() == ['motorway_onramp', 'motorway_onramp_widened', 'motorway_lanedrop']
    for name in road_names():
        s = load_scenario(name)
        assert s.road.kind == 'open' and s.road.length == 4000.0 and s.road.width == 10.2
        assert road_family(name) == 'authors2019+passing'
        assert s.strategy.passing and s.strategy.omega == 0.7     # authors2019 + passing
        assert s.demand.upstream
        assert len(s.demand.ramps) == len(s.road.on_ramps)
    # another family gives another strategy on the same road; the ring's names stay four
    paper = load_scenario('motorway_lanedrop', 'paper')
    assert paper.road == load_scenario('motorway_lanedrop').road and not paper.strategy.passing
    assert 'motorway_onramp' not in scenario_names('authors2019')


def test_profile_of_the_presets():
    """The on-ramp lowers the right edge to -3.4 m over its merge zone (a step at x0, a
    taper after x1); the width profile is the left edge; constants are dropped."""
    ramp = Profile.of(load_scenario('motorway_onramp').road)
    assert ramp.x.tolist() == [2000.0, 2000.0, 2300.0, 2350.0]
    assert ramp.right.tolist() == [0.0, -3.4, -3.4, 0.0]
    assert ramp.left.tolist() == [10.2] * 4
    assert ramp.widest == pytest.approx(13.6) and ramp.narrowest == pytest.approx(10.2)
    right, left = ramp.edges_at(np.array([1000.0, 2100.0, 2325.0, 3000.0]))
    assert right == pytest.approx([0.0, -3.4, -1.7, 0.0]) and left.tolist() == [10.2] * 4
    drop = Profile.of(load_scenario('motorway_lanedrop').road)
    assert drop.x.tolist() == [2000.0, 2150.0] and drop.left.tolist() == [10.2, 6.8]
    assert drop.edges_at(np.array([2075.0]))[1] == pytest.approx([8.5])
    wide = Profile.of(load_scenario('motorway_onramp_widened').road)
    assert wide.edges_at(np.array([2200.0]))[1] == pytest.approx([11.9])
    # the ring: constant edges, r = 0 and l = W
    ring = Profile.of(Road())
    assert ring.constant and ring.widest == 10.2
    assert [a.tolist() for a in ring.over(np.array([5.0]), np.array([9.0]))] == [[0.0], [10.2]]


def test_widening_helper():
    assert np.allclose(widening(10.2, 2000.0, 2400.0, 1.7, 100.0), (
        (0.0, 10.2), (1900.0, 10.2), (2000.0, 11.9), (2400.0, 11.9), (2500.0, 10.2)))


def test_queries_by_hand():
    px = np.array([10.0, 20.0, 20.0, 30.0])
    py = np.array([5.0, 3.0, 1.0, 1.0])                   # linear 5 -> 3, a jump to 1
    assert edge_extreme(px, py, 0.0, 9.0, 1.0) == 5.0
    assert edge_extreme(px, py, 12.0, 15.0, 1.0) == pytest.approx(4.0)
    assert edge_extreme(px, py, 12.0, 20.0, 1.0) == 1.0       # the jump's both values
    assert edge_extreme(px, py, 12.0, 20.0, -1.0) == pytest.approx(4.6)
    assert edge_extreme(px, py, 40.0, 50.0, 1.0) == 1.0
    assert edge_exit(px, py, 0.0, 4.0, 1.0) == pytest.approx(15.0)   # 5 -> 3 crosses 4
    assert edge_exit(px, py, 0.0, 2.0, 1.0) == 20.0                  # at the jump
    assert edge_exit(px, py, 16.0, 6.0, 1.0) == 16.0                 # already below
    assert edge_exit(px, py, 0.0, 0.5, 1.0) == np.inf                # never
    assert edge_exit(px, py, 0.0, 4.0, -1.0) == 0.0                  # the right edge: above
    assert edge_exit(px, py, 25.0, 2.0, -1.0) == np.inf


@settings(max_examples=60, deadline=None)
@given(data=st.data())
def test_queries_against_dense_sampling(data):
    """edge_extreme is the exact extreme over [a, b] and edge_exit the first point beyond a
    where the edge crosses e, against a dense sampling of random profiles with jumps."""
    m = data.draw(st.integers(1, 6))
    px = np.sort(np.array(data.draw(st.lists(st.integers(0, 20), min_size=m, max_size=m)),
                          dtype=float))
    py = np.array(data.draw(st.lists(st.floats(0, 5), min_size=m, max_size=m)))
    a = data.draw(st.floats(-2, 22))
    b = a + data.draw(st.floats(0, 10))
    xs = np.linspace(a, b, 4001)
    at = [py[k] for k in range(m) if a <= px[k] <= b]
    values = np.concatenate([np.interp(xs, px, py), at])
    assert edge_extreme(px, py, a, b, 1.0) == pytest.approx(values.min(), abs=1e-9)
    assert edge_extreme(px, py, a, b, -1.0) == pytest.approx(values.max(), abs=1e-9)
    e = data.draw(st.floats(0, 5))
    xs = np.linspace(a, a + 30, 30001)
    below = list(xs[np.interp(xs, px, py) < e][:1]) + [p for p, v in zip(px, py)
                                                        if p >= a and v < e]
    out = edge_exit(px, py, a, e, 1.0)
    if below:
        assert min(below) - 2e-3 <= out <= min(below) + 1e-9
    else:
        assert out == np.inf


def test_demand_profiles():
    ramp = ((0.0, 0.0), (600.0, 3600.0))                   # 0 -> 3600 veh/h over 10 min
    assert cumulative_demand(ramp, 600.0) == pytest.approx(300.0)
    assert cumulative_demand(ramp, 1200.0) == pytest.approx(900.0)
    steps = ((0.0, 3600.0), (100.0, 3600.0), (100.0, 7200.0))
    assert cumulative_demand(steps, 200.0) == pytest.approx(300.0)
    assert demand_rate(steps, 50.0) == 3600.0 and demand_rate(steps, 100.0) == 7200.0
    assert cumulative_demand(((0.0, 1800.0),), 3600.0) == pytest.approx(1800.0)
    assert cumulative_demand((), 100.0) == 0.0


@pytest.mark.parametrize('groups, match', [
    ({'road': {'kind': 'ring', 'profile': [[0, 10.2]]}}, 'road.kind'),
    ({'road': {'kind': 'motorway'}}, 'road.kind'),
    ({'road': {'profile': [[0, 10.2], [10, 1.0]]}}, 'road.profile'),
    ({'road': {'profile': [[0, 9.0], [10, 10.2]]}}, 'road.width'),
    ({'road': {'profile': [[10, 10.2], [0, 10.2]]}}, 'road.profile'),
    ({'road': {'profile': 'wide'}}, 'road.profile'),
    ({'road': {'on_ramps': [{'x0': 2000, 'x1': 1900}]}}, 'on_ramp.x1'),
    ({'road': {'on_ramps': [{'x0': 3900, 'x1': 3990}]}}, 'on_ramp.x1'),
    ({'road': {'on_ramps': [{'x0': 2000, 'x1': 2300, 'width': 1.0}]}}, 'on_ramp.width'),
    ({'demand': {'upstream': [[0, -5]]}}, 'demand.upstream'),
    ({'demand': {'ramps': []}}, 'demand.ramps'),
    ({'strategy': {'interaction_range': 4500.0}}, 'strategy.interaction_range'),
    ({'radio': {'loss': 0.1}}, 'radio'),
    ({'detectors': {'spacing': 0.0}}, 'detectors.spacing'),
])
def test_bad_road_parameters_are_refused(groups, match):
    with pytest.raises(ParameterError, match=match):
        load_scenario('motorway_onramp', **groups)


def test_ring_refuses_a_demand_and_keeps_its_fields():
    with pytest.raises(ParameterError, match='demand'):
        load_scenario('nominal_nudging', demand={'upstream': [[0, 1000]]})
    ring = load_scenario('nominal_nudging')
    assert ring.road == Road(length=1000.0, width=10.2) and ring.road.ring_length == 1000.0
    assert ring.demand == Demand() and ring.demand.empty
    assert load_scenario('motorway_onramp').road.ring_length == 16000.0
    assert OnRamp(x0=1.0, x1=2.0).width == 3.4
