"""Passing (model/passing.py, Strategy.passing): the reachable speeds and the lateral target
on hand-built frames, band-limited repulsion, the creep of eq. (14), and that it is off
(bit for bit) unless asked for."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from tf_core.model import forces, kernel, passing, strategy
from tf_core.params import OnRamp, Road, Strategy, load_scenario
from tf_core.road.neighbours import RingOrder
from tf_core.road.profile import Profile, widening

from .helpers import T, make_state

ROAD = Road()
NO_EDGES = np.empty(0)          # constant edges (tf_core.road.profile.Profile of the ring)
ON = Strategy(passing=True, safety='none')


def _target(state, i, s=ON, road=ROAD):
    return passing.targets(state, RingOrder.of(state.x), np.array([i]), s, road)[0]


def _speeds(state, i, s=ON, road=ROAD):
    p = passing.coefficients(s)
    fwd = np.empty(100)
    ring = RingOrder.of(state.x)
    arrays = passing.ring_arrays(state.x, state.y, state.vx, state.length, state.width,
                                 ring.order, np.empty(5 * state.n))
    count = passing.reachable_speeds(int(ring.rank[i]), arrays,
                                     float(state.desired_speed[i]), road.length, road.width,
                                     NO_EDGES, NO_EDGES, NO_EDGES, float(state.length.max()),
                                     s.interaction_range, 0.0, p, fwd)
    lo = 0.5 * state.width[i] + s.passing_clearance
    return lo + s.passing_grid * np.arange(count), fwd[:count].copy(), fwd[count]


def test_reachable_speed_of_one_blocker_by_hand():
    """A vehicle at 10 m/s with a 50 m gap ahead: min(sqrt(10^2 + 2 b_c 50), 10 + 50 / H)
    where the bodies (with the clearance) overlap, v_d elsewhere and at the ego's place."""
    ego_y, other_y = 5.0, 5.5
    state = make_state([100.0, 154.5], [ego_y, other_y], vx=[25.0, 10.0], vd=30.0)
    centres, fwd, own = _speeds(state, 0)
    gap = 54.5 - 4.5
    expect = min(math.sqrt(100.0 + 2.0 * ON.passing_decel * gap),
                 10.0 + gap / ON.passing_horizon)
    band = 1.8 + ON.passing_clearance
    blocked = np.abs(centres - other_y) < band
    np.testing.assert_allclose(fwd[blocked], expect, rtol=1e-15)
    np.testing.assert_array_equal(fwd[~blocked], 30.0)
    assert own == pytest.approx(expect, rel=1e-15)
    assert blocked.any() and (~blocked).any()


def test_stopped_vehicle_ahead_sends_the_ego_beside_it_and_free_road_keeps_it():
    """Stopped 40 m ahead in the ego's band: the target clears the stopped body by the
    clearance, on the side with less lateral travel; alone on the road: its own place."""
    stopped = make_state([100.0, 145.0], [4.0, 3.6], vx=[25.0, 0.0], vd=30.0)
    y_to = _target(stopped, 0)
    assert y_to > 4.0 + 0.5                                   # left of it: shorter way
    assert y_to - 3.6 >= 1.8 + ON.passing_clearance - 1e-9    # clears its band
    alone = make_state([100.0], [4.0], vx=25.0)
    assert _target(alone, 0) == 4.0


def test_small_gain_is_ignored_but_a_move_under_way_goes_on():
    """Hysteresis: a candidate that promises less than the margin is not taken from rest;
    the same one is taken while the ego already moves towards it."""
    s = Strategy(passing=True, safety='none', passing_lateral_cost=0.0)
    # a leader slightly slower than v_d, a little to the right: the free band on the
    # left (the nearest) gains ~0.2 m/s, less than the margin
    state = make_state([100.0, 130.0], [4.0, 3.8], vx=[28.0, 28.5], vd=30.0)
    assert _target(state, 0, s) == 4.0
    moving = make_state([100.0, 130.0], [4.0, 3.8], vx=[28.0, 28.5], vy=[0.5, 0.0],
                        vd=30.0)
    assert _target(moving, 0, s) > 4.0


def test_vehicle_alongside_or_fast_follower_in_the_way_holds_the_move():
    """The stopped blocker ahead makes the ego want to go left; a vehicle alongside on the
    left, or a fast one behind there that could not stop behind the ego, holds it; a slow
    one far behind does not."""
    base_x, base_y = [100.0, 130.0], [2.0, 2.0]
    free = make_state(base_x, base_y, vx=[20.0, 0.0], vd=30.0)
    y_free = _target(free, 0)
    assert y_free > 2.0
    alongside = make_state(base_x + [101.0], base_y + [4.2], vx=[20.0, 0.0, 20.0], vd=30.0)
    assert _target(alongside, 0) == 2.0
    # behind at 35 m/s, 20 m back: 35^2 > 2 * 4.5 * gap + 20^2, it could not stop behind
    fast = make_state(base_x + [80.0], base_y + [4.2], vx=[20.0, 0.0, 35.0], vd=30.0)
    assert _target(fast, 0) == 2.0
    slow = make_state(base_x + [80.0], base_y + [4.2], vx=[20.0, 0.0, 15.0], vd=30.0)
    assert _target(slow, 0) == y_free


def test_lateral_speed_profile():
    """At passing_lateral_speed far from the target, sqrt(2 a |dy|) near it, signed."""
    p = passing.coefficients(ON)
    assert passing.lateral_speed(1.0, 5.0, p) == ON.passing_lateral_speed
    near = passing.lateral_speed(5.0, 4.9, p)
    assert near == pytest.approx(-math.sqrt(2.0 * ON.passing_lateral_accel * 0.1))


def test_band_limited_repulsion_acts_sideways_only_beside_the_band():
    """A repelling leader whose body clears the ego's by more than the clearance keeps its
    lateral force but loses its x component; one in the band keeps both (the authors'
    lateral aura margins make both repel)."""
    s = load_scenario('nominal_nudging', 'authors2019', strategy={'safety': 'none'}).strategy
    state = make_state([100.0, 104.0, 104.5], [4.0, 6.5, 4.3], vx=[20.0, 19.0, 19.0])
    ring = RingOrder.of(state.x)
    rep = forces.repulsion(state, ring, np.array([0]), s, ROAD.length)
    lim = forces.band_limited(rep, state, np.array([0]), 0.3)
    for c in range(rep.fx.shape[1]):
        if not rep.chosen[0, c]:
            continue
        j = rep.index[0, c]
        beside = abs(state.y[j] - 4.0) - 1.8 >= 0.3
        assert lim.fx[0, c] == (0.0 if beside else rep.fx[0, c])
        assert lim.fy[0, c] == rep.fy[0, c]
    assert rep.chosen[0].sum() == 2


def test_creep_lets_a_stopped_vehicle_steer_out():
    """Stopped right behind a stopped vehicle with room beside: with passing it moves
    sideways (|f_y| > 0 within beta creep / T), without it eq. (14) pins it."""
    state = make_state([100.0, 104.7], [3.0, 3.0], vx=[0.0, 0.0], vd=30.0)
    for family in ('paper', 'authors2019'):
        s = load_scenario('nominal_nudging', family, strategy={'safety': 'filter'})
        on = s.strategy.__class__(**{**vars(s.strategy), 'passing': True})
        off = kernel.evaluate(state, s.strategy, ROAD, T)
        out = kernel.evaluate(state, on, ROAD, T)
        assert off.fy[0] == 0.0
        assert abs(out.fy[0]) > 0.0
        assert abs(out.fy[0]) * T <= on.beta * on.passing_creep + 1e-12
        ref = strategy.evaluate(state, on, ROAD, T)
        assert ref.fy[0] == pytest.approx(out.fy[0], abs=1e-12)


def test_passing_off_is_the_strategy_unchanged():
    """Changing passing's coefficients while passing is off changes nothing."""
    rng = np.random.default_rng(3)
    from .helpers import random_state
    state = random_state(rng, 40, span=200.0)
    s = load_scenario('nominal_nudging', 'authors2019').strategy
    tuned = s.__class__(**{**vars(s), 'passing_margin': 0.5, 'passing_clearance': 1.0,
                           'passing_creep': 5.0})
    a, b = kernel.evaluate(state, s, ROAD, T), kernel.evaluate(state, tuned, ROAD, T)
    assert a.fx.tobytes() == b.fx.tobytes() and a.fy.tobytes() == b.fy.tobytes()


@pytest.mark.parametrize('name, value', [('passing_horizon', 0.0), ('passing_grid', -1.0),
                                         ('passing_margin', -0.1), ('passing', 1)])
def test_bad_passing_values_are_refused(name, value):
    with pytest.raises(ValueError, match=f'strategy.{name}='):
        Strategy(**{name: value})


@settings(max_examples=300, deadline=None)
@given(v=st.floats(0.0, 60.0), gap=st.floats(0.0, 1000.0), two_b=st.floats(0.1, 20.0),
       horizon=st.floats(0.5, 60.0), near=st.booleans(), shift=st.integers(-3, 3))
@example(v=10.0, gap=0.0, two_b=4.0, horizon=20.0, near=True, shift=0)
@example(v=0.0, gap=0.0, two_b=4.0, horizon=20.0, near=False, shift=0)
@example(v=4.6e-248, gap=0.0, two_b=4.0, horizon=20.0, near=False, shift=0)  # v^2 underflows
def test_reachable_speed_without_the_root_is_the_expression(v, gap, two_b, horizon, near,
                                                            shift):
    """passing._reachable skips the root where the linear term is clearly the smaller: the
    same float as min(sqrt(v^2 + 2 b_c g), v + g / H), also within ulps of the crossing
    g = H (2 b_c H - 2 v), where the two terms are equal."""
    if near:
        cross = horizon * (two_b * horizon - 2.0 * v)
        if cross <= 0.0:
            return
        gap = float(cross)
        for _ in range(abs(shift)):
            gap = math.nextafter(gap, math.inf if shift > 0 else 0.0)
    expect = min(math.sqrt(v * v + two_b * gap), v + gap / horizon)
    assert passing._reachable(v, gap, two_b, horizon) == expect


@settings(max_examples=150, deadline=None)
@given(data=st.data())
def test_edge_speeds_equal_each_candidates_own(data):
    """passing._edge_speeds (one edge's exit where the other lies beyond the reach) gives
    every candidate, and the ego's own position, what _edge_speed gives it alone, where
    its body crosses an edge's nearest position ahead: on random on-ramps, widenings and
    lane drops, for any ego, clearance and grid."""
    ramp = OnRamp(x0=data.draw(st.floats(100.0, 400.0)), x1=data.draw(st.floats(450.0, 700.0)),
                  width=data.draw(st.floats(1.0, 4.0)), taper=data.draw(st.floats(0.5, 80.0)))
    by = data.draw(st.sampled_from([-3.4, -1.7, 1.7, 3.4]))
    shape = widening(10.2, data.draw(st.floats(300.0, 900.0)), 950.0, by,
                     data.draw(st.floats(0.5, 150.0)))
    road = Road(kind='open', length=1500.0, profile=shape if data.draw(st.booleans()) else (),
                on_ramps=(ramp,) if data.draw(st.booleans()) else ())
    profile = Profile.of(road)
    if profile.constant:
        return
    x_e = data.draw(st.floats(0.0, 1200.0))
    l_e, w_e = data.draw(st.floats(3.0, 15.0)), data.draw(st.floats(1.5, 2.6))
    clear, step = data.draw(st.floats(0.0, 0.5)), data.draw(st.sampled_from([0.1, 0.2, 0.5]))
    reach, horizon = data.draw(st.floats(20.0, 450.0)), 20.0
    rear, front = x_e - 0.5 * l_e, x_e + 0.5 * l_e
    px, pr, pl = profile.x, profile.right, profile.left
    right, left = passing._footprint(x_e, l_e, profile.widest, px, pr, pl)
    lo, count = passing._grid(w_e, right, left, clear, step)
    y_e = data.draw(st.floats(right, left))
    fwd = np.full(count + 1, 1e9)
    passing._edge_speeds(y_e, w_e, rear, front, lo, count, px, pr, pl, clear, step, reach,
                         4.0, horizon, fwd)
    r_ahead = profile.over(np.array([rear]), np.array([front + reach]))[0][0]
    l_ahead = profile.over(np.array([rear]), np.array([front + reach]))[1][0]
    half = 0.5 * w_e + clear
    expect = np.full(count + 1, 1e9)
    for g in range(count + 1):
        y_c = lo + g * step if g < count else y_e
        if y_c - half < r_ahead or y_c + half > l_ahead:
            expect[g] = min(1e9, passing._edge_speed(y_c, w_e, rear, front, clear, reach, px,
                                                     pr, pl, 4.0, horizon))
    np.testing.assert_array_equal(fwd, expect)
