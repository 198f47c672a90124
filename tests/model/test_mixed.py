"""Mixed traffic in the batch engine (sim/humans.py, the kernel's ``cav`` mask,
safety/blame.py): the all-CAV run unchanged, who is human, humans that do not nudge, the
filter's worst case of a human, and CAVs among adversarial humans with no crash a CAV
caused."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tf_core.model import kernel
from tf_core.model.kernel import accelerations_fn
from tf_core.params import ParameterError, load_scenario
from tf_core.road.neighbours import RingOrder, ring_offset
from tf_core.safety.blame import CrashCauses, Limits, cause
from tf_core.safety.monitor import overlapping_pairs
from tf_core.safety.stopping import human_stopping_distance
from tf_core.sim import engine, humans, kinds
from tf_core.sim.kinematics import advance

from .helpers import make_state

BASE = load_scenario('nominal_nudging', 'authors2019')
FN = accelerations_fn(BASE.strategy, BASE.road, 0.2)


def test_a_share_of_one_is_the_all_cav_run_bit_for_bit():
    a = engine.run(BASE, 60, 3, steps=200, record=True)
    b = engine.run(BASE.replace(traffic={'cav_share': 1.0}), 60, 3, steps=200, record=True)
    for key in ('x', 'y', 'vx', 'vy'):
        assert a.trajectory[key].tobytes() == b.trajectory[key].tobytes()
    assert b.humans == 0


def test_an_all_cav_mask_and_the_strategys_limits_are_the_kernel_without_them():
    rng = np.random.default_rng(5)
    state = engine.init(BASE, 80, 2)
    state = state.replace(vx=rng.uniform(0, 30, state.n), vy=rng.uniform(-0.5, 0.5, state.n))
    ego = np.arange(0, 80, 3)
    a = FN(state, ego=ego)
    limits = kinds.limits(BASE, np.zeros(state.n, dtype=bool))
    b = FN(state, ego=ego, kind=np.ones(state.n, dtype=np.uint8), limits=limits)
    assert a.fx.tobytes() == b.fx.tobytes() and a.fy.tobytes() == b.fy.tobytes()
    assert (a.changed == b.changed).all() and (a.unsafe_pairs == b.unsafe_pairs).all()


def test_who_is_human_is_drawn_from_the_seed_on_its_own_stream():
    s = BASE.replace(traffic={'cav_share': 0.8})
    m = kinds.human_mask(s, 100, 4)
    assert m.sum() == 20
    assert (m == kinds.human_mask(s, 100, 4)).all()
    assert not (m == kinds.human_mask(s, 100, 5)).all()
    # the placement of 4.G is the all-CAV one, the humans moved onto their lanes' centres
    state = humans.on_lanes(engine.init(s, 100, 4), m, s)
    cav = engine.init(BASE, 100, 4)
    assert state.x.tobytes() == cav.x.tobytes()
    assert set(np.round(state.y[m], 12)) <= {1.7, 5.1, 8.5}
    assert (state.y[~m] == cav.y[~m]).all()


def test_mixed_traffic_is_refused_where_it_does_not_run_yet():
    with pytest.raises(ParameterError, match='traffic.cav_share'):
        BASE.replace(traffic={'cav_share': 0.5}, radio={'loss': 0.1})
    with pytest.raises(ParameterError, match='traffic.cav_share'):
        load_scenario('motorway_onramp', traffic={'cav_share': 0.5})
    with pytest.raises(ParameterError, match='traffic.cav_share'):
        BASE.replace(traffic={'cav_share': 1.5})


def test_a_human_does_not_nudge():
    """A CAV with a vehicle 12 m behind it in its band: a CAV there nudges it (a larger
    f_x and f_y than alone), a human there does not (the CAV's command alone)."""
    pair = make_state([100.0, 88.0], [5.3, 5.1], vx=20.0, vd=30.0)
    alone = make_state([100.0], [5.3], vx=20.0, vd=30.0)
    one = FN(alone)
    nudged = FN(pair, ego=np.array([0]))
    human_behind = FN(pair, ego=np.array([0]), kind=np.array([1, 0]))
    assert nudged.fx[0] > one.fx[0]
    assert human_behind.fx[0] == one.fx[0] and human_behind.fy[0] == one.fy[0]


def test_the_filter_takes_a_human_follower_at_its_worst_case():
    """A CAV 30 m ahead of a vehicle in the lane to its right, moving towards it at 1.4
    m/s with 0.6 m between them. Behind it a CAV could stop (L holds: no bound on the
    CAV's side); a human, who may go on at u_x^b+ for its 1 s and for as long as the CAV
    may still take to enter its band (1.4 / u_y^b + 2 T), could not: the pair keeps Y and
    the CAV's lateral command is clipped to its wall. 80 m ahead that still holds (a human
    merely reacting late could stop there); 100 m ahead it is free."""
    def command(gap, follower_is_cav):
        state = make_state([100.0, 100.0 + gap + 4.5], [1.7, 1.7 + 1.8 + 0.6], vx=25.0,
                           vy=[0.0, -1.4], vd=30.0)
        return FN(state, ego=np.array([1]), kind=np.array([int(follower_is_cav), 1]))
    behind_cav, behind_human = command(30.0, True), command(30.0, False)
    assert not behind_cav.changed[0] and behind_human.changed[0]
    assert behind_human.fy[0] > behind_cav.fy[0] + 0.3
    assert command(80.0, False).changed[0] and not command(100.0, False).changed[0]
    u, t = BASE.strategy.uy_max, 0.2
    assert kernel._human_follow(25.0, 2.0, 4.5, 1.0, 1.4, u, t) == pytest.approx(
        kernel._human_stop(25.0, 2.0, 4.5, 1.0 + 1.4 / u + 2 * t, t))
    assert kernel._human_stop(25.0, 2.0, 4.5, 1.0, t) < 80.0 + kernel._stopping_distance(
        25.0, 4.5, t) < kernel._human_follow(25.0, 2.0, 4.5, 1.0, 1.4, u, t)
    # the worst case's distance: 25 m/s x 1 s + 2 m/s^2 x 1 s^2 / 2, then braking at 4.5
    assert kernel._human_stop(25.0, 2.0, 4.5, 1.0, 0.2) == pytest.approx(
        25.0 + 1.0 + kernel._stopping_distance(27.0, 4.5, 0.2))
    for v in (0.0, 3.7, 25.0, 38.2):          # the numpy form the blame module takes
        assert human_stopping_distance(v, 2.0, 3.5, 1.0, 0.2) == pytest.approx(
            kernel._human_stop(v, 2.0, 3.5, 1.0, 0.2), rel=1e-12)


def test_a_cav_keeps_the_range_rule_against_the_humans_its_sensors_cannot_see():
    """A human 400 m ahead, beyond the 200 m sensing range. A CAV at 5 m/s moving sideways
    at 1 m/s could not keep L against a human coming at the humans' top desired speed
    (35 m/s) from just beyond the range behind: it freezes sideways (brakes its lateral
    speed harder than among CAVs alone); with a 500 m sensing range it sees that no human
    is near and drives as among CAVs. At 45 m/s it could not stop within the range: a
    human stopped just beyond it ahead makes it brake."""
    def command(vx, vy, kind, sensing_range=200.0):
        strategy = dataclasses.replace(BASE.strategy, sensing_range=sensing_range)
        state = make_state([100.0, 500.0], [5.1, 1.7], vx=[vx, 20.0], vy=[vy, 0.0],
                           vd=[50.0, 35.0])
        return accelerations_fn(strategy, BASE.road, 0.2)(
            state, ego=np.array([0]), kind=np.array(kind, dtype=np.uint8))
    cavs, mixed = command(5.0, 1.0, [1, 1]), command(5.0, 1.0, [1, 0])
    assert mixed.changed[0] and mixed.fy[0] < cavs.fy[0] - 0.1
    far = command(5.0, 1.0, [1, 0], sensing_range=500.0)
    assert (far.fx[0], far.fy[0]) == (cavs.fx[0], cavs.fy[0])
    assert command(45.0, 0.0, [1, 1]).fx[0] > 0.0 > command(45.0, 0.0, [1, 0]).fx[0]
    assert command(45.0, 0.0, [1, 0], sensing_range=500.0).fx[0] > 0.0


def test_the_cavs_share_what_their_sensors_see():
    """Collective perception: a human is seen where some CAV's sensors reach it, and the
    range rule starts where no CAV's do. CAVs at 100, 300 and 900 m on the 1 km ring, 200
    m of sensing: the ring is seen from 700 m round to 500 m, so a human at 450 m is seen
    (by the CAV at 300), one at 600 m is not; from the CAV at 100 the unseen stretch begins
    400 m ahead and ends 400 m behind. CAVs every 300 m see the whole ring: no range rule, and
    the CAV drives as among CAVs alone."""
    x = np.array([100.0, 300.0, 900.0, 450.0, 600.0])
    kind = np.array([1, 1, 1, 0, 0], dtype=np.uint8)
    ring = RingOrder.of(x)
    covered, ahead, behind = kernel.coverage(x, kind, ring.order, 1000.0, 200.0)
    assert covered.tolist() == [False, False, False, True, False]
    assert (ahead[0], behind[0]) == (400.0, 400.0)
    assert (ahead[1], behind[1], ahead[2], behind[2]) == (200.0, 600.0, 600.0, 200.0)
    state = make_state([100.0, 400.0, 700.0, 550.0], [5.1, 1.7, 1.7, 1.7],
                       vx=[5.0, 20.0, 20.0, 20.0], vy=[1.0, 0.0, 0.0, 0.0],
                       vd=[50.0, 35.0, 35.0, 35.0])
    seen = FN(state, ego=np.array([0]), kind=np.array([1, 1, 1, 0], dtype=np.uint8))
    alone = FN(state, ego=np.array([0]), kind=np.array([1, 1, 1, 1], dtype=np.uint8))
    assert (seen.fx[0], seen.fy[0]) == (alone.fx[0], alone.fy[0])
    lone = FN(state, ego=np.array([0]), kind=np.array([1, 0, 0, 0], dtype=np.uint8))
    assert lone.fy[0] < alone.fy[0] - 0.1                # frozen sideways


def test_a_crash_is_caused_by_who_moved_into_the_band_or_else_the_follower():
    def states(ys_a, ys_b, xs=(100.0, 104.0)):
        return [make_state(list(xs), [ya, yb], width=1.8) for ya, yb in zip(ys_a, ys_b)]
    # b (ahead) moves right into a's band: b caused it
    assert cause(states([1.7, 1.7, 1.7], [4.0, 3.5, 3.0]), 0, 1, 1000.0) == 1
    # both in one band all along: the follower (a, behind)
    assert cause(states([1.7, 1.7], [1.8, 1.8]), 0, 1, 1000.0) == 0
    assert cause(states([1.8, 1.8], [1.7, 1.7], xs=(104.0, 100.0)), 0, 1, 1000.0) == 1


def test_a_human_that_swerves_towards_a_cav_beside_it_caused_the_crash():
    """A human (a, at 1.7) side by side with a CAV (b, at 3.8): the human starts moving
    towards it, then the CAV too, faster, and they touch: the human caused it (its lateral
    speed towards the CAV grew where they relied on their lateral gap); a CAV alone moving
    in is the cause."""
    lim = Limits(4.5, 1.0, 2.0, 0.2)
    def states(ys_a, vys_a, ys_b, vys_b):
        return [make_state([100.0, 101.0], [ya, yb], vx=20.0, vy=[va, vb], width=1.8)
                for ya, va, yb, vb in zip(ys_a, vys_a, ys_b, vys_b)]
    human = np.array([True, False])
    swerve = states([1.7, 1.7, 1.75, 1.8], [0.0, 0.0, 0.25, 0.25],
                    [3.8, 3.8, 3.7, 3.5], [0.0, 0.0, -0.5, -1.0])
    assert cause(swerve, 0, 1, 1000.0, human, lim) == 0
    assert cause(swerve, 0, 1, 1000.0) == 1                  # by the band rule alone
    steady = states([1.7] * 4, [0.0] * 4, [3.8, 3.8, 3.7, 3.5], [0.0, 0.0, -0.5, -1.0])
    assert cause(steady, 0, 1, 1000.0, human, lim) == 1
    # a CAV (b) moving into a human's (a) band 40 m ahead of it, both at 10 m/s: no cut-in
    # (the human could stop), so the crash later is the follower's
    roomy = [make_state([100.0, 144.5], [1.7, yb], vx=10.0, width=1.8)
             for yb in (3.8, 3.0, 2.5, 2.0)]
    assert cause(roomy, 0, 1, 1000.0, human, lim) == 0
    assert cause(roomy, 0, 1, 1000.0) == 1                   # the band rule alone
    # a human truck (a, 15 m) creeping at 0.05 m/s 1.4 m behind a CAV truck that moves
    # into its band: with a truck's own limits (1 m/s^2 up, 3.5 down) it could stop, with
    # a car's (2 up) it could not; the blame takes the follower's own limits
    creep = [make_state([100.0, 116.4], [1.7, yb], vx=[0.05, 0.0], length=15.0,
                        width=2.5) for yb in (4.3, 4.21, 4.19)]
    own = Limits(4.5, 1.0, 2.0, 0.2, np.array([[3.5, 3.5], [1.0, 1.0]]))
    assert cause(creep, 0, 1, 1000.0, human, own) == 0
    assert cause(creep, 0, 1, 1000.0, human, lim) == 1


def _human_commands(state, ring, human_idx, rng, s):
    """Adversarial humans within their bounds, holding their lane: a random u_x, mostly
    in [-1, u_x^b+] up to the desired speed, and for one human in twenty each step full
    braking at u_x^b- (kept only where the human can still stop behind its leader, as any
    human within its bounds can)."""
    st_ = s.strategy
    b, t = -st_.ux_min, s.measurement.time_step
    fx = np.where(rng.random(human_idx.size) < 0.05, st_.ux_min,
                  rng.uniform(-1.0, st_.ux_max, human_idx.size))
    fx = np.minimum(fx, (state.desired_speed[human_idx] - state.vx[human_idx]) / t)
    fy = np.zeros(human_idx.size)
    order, rank = ring.order, ring.rank
    n = state.n
    for k, i in enumerate(human_idx):
        budget = np.inf
        for step in range(1, n):
            j = order[(rank[i] + step) % n]
            d = ring_offset(state.x[j] - state.x[i], s.road.length)
            if d > 300.0:
                break
            if abs(state.y[j] - state.y[i]) < 0.5 * (state.width[i] + state.width[j]):
                gap = d - 0.5 * (state.length[i] + state.length[j])
                budget = min(budget, gap + kernel._stopping_distance(state.vx[j], b, t))
        if budget < np.inf:
            fx[k] = min(fx[k], kernel._wall_limit(budget, state.vx[i], b, t))
        fx[k] = max(fx[k], max(-b, -state.vx[i] / t))
        fy[k] = min(max(-state.vy[i] / t, -st_.uy_max), st_.uy_max)
    return fx, fy


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 10 ** 6), share=st.sampled_from([0.2, 0.5, 0.8]),
       n=st.sampled_from([40, 90, 140]))
def test_cavs_among_adversarial_humans_cause_no_crash(seed, share, n):
    s = BASE.replace(traffic={'cav_share': share}, measurement={'steps': 300, 'window': 300})
    t = s.measurement.time_step
    state = engine.init(s, n, seed)
    kind = kinds.kinds(s, n, seed)
    human = kind == 0
    state = humans.on_lanes(state, human, s)
    cavs, human_idx = np.flatnonzero(~human), np.flatnonzero(human)
    rng = np.random.default_rng(seed)
    causes = CrashCauses(state, human, s.road.length, Limits(4.5, 1.0, 2.0, t))
    for k in range(1, 301):
        ring = RingOrder.of(state.x)
        cmd = FN(state, ego=cavs, ring=ring, kind=kind)
        fx, fy = np.zeros(n), np.zeros(n)
        fx[cavs], fy[cavs] = cmd.fx, cmd.fy
        fx[human_idx], fy[human_idx] = _human_commands(state, ring, human_idx, rng, s)
        new = advance(state, fx, fy, t, s.road.length)
        causes.on_step(k, state, cmd, new, RingOrder.of(new.x))
        state = new
    assert causes.by_cav == 0


@pytest.mark.parametrize('share', [0.0, 0.5])
def test_a_mixed_run_counts_its_crashes_by_cause(share):
    s = BASE.replace(traffic={'cav_share': share})
    r = engine.run(s, 60, 2, steps=600)
    assert r.humans == round((1 - share) * 60)
    assert r.crashes == r.crashes_by_cav + r.crashes_by_human
    assert r.crashes_by_cav == 0
    assert r.flow_veh_h > 0


def test_trucks_are_drawn_placed_and_capped():
    s = BASE.replace(traffic={'truck_share': 0.1})
    truck, length = kinds.trucks(s, 150, 3)
    assert truck.sum() == 15
    state = engine.init(s, 150, 3)
    assert np.all((state.length[truck] >= 12.0) & (state.length[truck] <= 17.0))
    assert np.all(state.width[truck] == 2.5)
    assert np.all(state.desired_speed[truck] <= 25.0)
    assert not overlapping_pairs(state, s.road.length)
    car = engine.init(BASE, 150, 3)
    assert (state.length[~truck] == car.length[~truck]).all()
    # a truck keeps its own limits: braking at most 3.5, accelerating at most 1 m/s^2
    lim = kinds.limits(s, truck)
    assert set(lim[0]) == {3.5, 4.5} and set(lim[1]) == {1.0, 2.0}


def test_a_truck_follower_brakes_earlier_and_within_its_limits():
    """A follower at 20 m/s 60 m behind a vehicle at rest: a car (D(20) = 44 m at 4.5
    m/s^2) need not brake; a truck, braking at most 3.5 m/s^2 (D = 57 m), must, and the
    filter makes it; 50 m behind, each brakes at its own limit."""
    def fx(gap, brake):
        state = make_state([100.0, 104.5 + gap], [5.1, 5.1], vx=[20.0, 0.0], vd=30.0)
        cmd = FN(state, ego=np.array([0]), limits=np.array([[brake, 4.5], [2.0, 2.0]]))
        return cmd.fx[0], cmd.changed[0]
    car, truck = fx(60.0, 4.5), fx(60.0, 3.5)
    assert car[0] > 0.0 and not car[1]
    assert -3.5 <= truck[0] < 0.0 and truck[1]
    assert fx(50.0, 4.5)[0] == -4.5 and fx(50.0, 3.5)[0] == -3.5
    free = make_state([100.0], [5.1], vx=10.0, vd=30.0)
    assert FN(free, limits=np.array([[3.5], [1.0]])).fx[0] <= 1.0


def test_a_mixed_run_with_trucks_has_no_crash_caused_by_a_cav():
    s = BASE.replace(traffic={'cav_share': 0.8, 'truck_share': 0.1})
    r = engine.run(s, 80, 4, steps=600)
    assert r.crashes_by_cav == 0 and r.road_exits == 0


def test_emergency_vehicles_are_cav_cars_with_their_speed():
    s = BASE.replace(traffic={'cav_share': 0.5, 'truck_share': 0.2, 'emergency': 3})
    kind = kinds.kinds(s, 100, 2)
    truck, _ = kinds.trucks(s, 100, 2)
    ev = kind == kernel.EMERGENCY
    assert ev.sum() == 3 and not truck[ev].any()
    assert (kind == kernel.HUMAN).sum() == 50
    state = humans.with_emergency(engine.init(s, 100, 2), kind, s)
    assert np.all(state.desired_speed[ev] == 40.0)
    with pytest.raises(ParameterError, match='traffic.emergency=80') as err:
        kinds.kinds(BASE.replace(traffic={'cav_share': 0.5, 'emergency': 80}), 100, 2)
    assert err.value.name == 'traffic.emergency'


def test_a_cav_ahead_of_an_emergency_vehicle_makes_way():
    """A CAV 30 m ahead of an emergency vehicle in its band (0.2 m to its left) heads for the
    nearer side of its band, to the left; with yield_range 0, or an ordinary CAV behind, or
    the emergency vehicle 200 m behind, it does not."""
    def fy(kind_behind, gap=30.0, strategy=BASE.strategy):
        state = make_state([100.0, 100.0 + gap], [5.1, 5.3], vx=25.0, vd=[40.0, 30.0])
        fn = accelerations_fn(strategy, BASE.road, 0.2)
        return fn(state, ego=np.array([1]), kind=np.array([kind_behind, 1])).fy[0]
    ordinary = fy(kernel.CAV)
    assert fy(kernel.EMERGENCY) > ordinary + 0.5
    assert fy(kernel.EMERGENCY, 200.0) == fy(kernel.CAV, 200.0)
    no_yield = load_scenario('nominal_nudging', 'authors2019+no_yield').strategy
    assert fy(kernel.EMERGENCY, strategy=no_yield) == ordinary


def test_an_emergency_vehicle_run_measures_both_speeds():
    s = load_scenario('nominal_nudging', 'authors2019+passing', traffic={'emergency': 1})
    r = engine.run(s, 60, 1, steps=500)
    assert r.emergency_speed_m_s > 0.0 and r.cav_speed_m_s > 0.0
    assert r.crashes == 0
