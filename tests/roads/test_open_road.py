"""The open road (sim/open_road.py, sim/boundaries.py): vehicles are conserved at every
step, no vehicle ever enters where the safety filter's invariant would not hold with it
placed, and the filter keeps every vehicle on a road whose width varies (docs/safety.md,
"A road whose width varies"), under random demands and under adversarial commands."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from tf_core.model import kernel, strategy
from tf_core.params import ParameterError, load_scenario
from tf_core.road.profile import Profile
from tf_core.safety import filter as sf
from tf_core.safety.filter import CHECK_TOL
from tf_core.safety.stopping import stopping_distance
from tf_core.sim import open_road
from tf_core.sim.boundaries import boundaries
from tf_core.state import Commands

T = 0.2
RAMP = {'x0': 300.0, 'x1': 420.0, 'width': 3.4, 'taper': 40.0, 'speed': 25.0}
DROP = [[0, 10.2], [550, 10.2], [610, 6.8]]
WIDE = [[0, 10.2], [250, 10.2], [300, 11.9], [480, 11.9], [530, 10.2]]


def small_road(profile=(), ramp=True, upstream=6000.0, on_ramp=1200.0, family=None,
               steps=600, **groups):
    """An 800 m open road (Delta 200 m) with the given width profile and an on-ramp."""
    road = {'length': 800.0, 'profile': list(profile), 'on_ramps': [RAMP] if ramp else []}
    demand = groups.pop('demand', {'upstream': [[0, upstream]],
                                   'ramps': [[[0, on_ramp]]] if ramp else []})
    strat = {'interaction_range': 200.0, **groups.pop('strategy', {})}
    return load_scenario('motorway_onramp', family, road=road, demand=demand,
                         strategy=strat, measurement={'steps': steps, 'window': steps},
                         **groups)


def road_invariant_broken(state, s) -> np.ndarray:
    """(n,) the vehicles whose lateral stopping edge leaves the road somewhere along the
    stretch they need to stop (the invariant's road condition, checked on its own)."""
    b, u = -s.strategy.ux_min, s.strategy.uy_max
    profile = Profile.of(s.road)
    rear = state.x - 0.5 * state.length
    end = state.x + 0.5 * state.length + stopping_distance(state.vx, b, T)
    right, left = profile.over(rear, end)
    half = 0.5 * state.width
    top = state.y + half + stopping_distance(state.vy, u, T)
    bottom = state.y - half - stopping_distance(-state.vy, u, T)
    return (top > left + CHECK_TOL) | (bottom < right - CHECK_TOL)


class Checks:
    """Observer: conservation, and the invariant of every state a step leaves (with the
    vehicles that entered in it)."""

    def __init__(self, s):
        self.s = s
        self.steps = 0
        self.entered_any = 0

    def on_road_step(self, k, state, ring, bounds, ledger):
        left = sum(1 for e in ledger.exit if e >= 0)
        arrived = sum(b.arrived for b in bounds)
        queued = sum(b.queued for b in bounds)
        assert arrived == left + state.n + queued, f'vehicles not conserved at step {k}'
        assert ledger.entered == left + state.n == sum(b.entered for b in bounds)
        assert all(e <= k for e in ledger.entry) and np.all(state.x < self.s.road.length)
        self.steps += 1
        if state.n == 0:
            return
        self.entered_any = max(self.entered_any, state.n)
        # the pairs: the filter's own test on the state (zero nominal commands)
        out = sf.apply(state, ring, np.arange(state.n), np.zeros(state.n),
                       np.zeros(state.n), self.s.strategy, self.s.road, T)
        assert out.unsafe_pairs.sum() == 0, f'a pair neither L nor Y at step {k}'
        assert not road_invariant_broken(state, self.s).any(), f'road condition at {k}'


def test_conservation_and_safety_on_each_preset_shape():
    """An on-ramp, a widening and a lane drop: every step conserves the vehicles and keeps
    the invariant; the exact measurement counts nothing; traffic flows through."""
    for profile, ramp in (((), True), (WIDE, True), (DROP, False)):
        s = small_road(profile, ramp, steps=500)
        checks = Checks(s)
        r = open_road.run(s, 3, observers=(checks,))
        assert checks.steps == 500 and r.left > 100
        assert (r.crashes, r.road_exits, r.unsafe_pairs) == (0, 0, 0)
        assert sum(r.arrived) == r.left + r.present + sum(r.queued)
        if ramp:
            assert r.entered[1] > 20                       # the ramp's vehicles merge in


@settings(max_examples=10, deadline=None)
@given(seed=st.integers(0, 2 ** 31 - 1), shape=st.sampled_from(['plain', 'wide', 'drop']),
       upstream=st.lists(st.floats(0.0, 30000.0), min_size=1, max_size=4),
       on_ramp=st.floats(0.0, 6000.0), family=st.sampled_from(['authors2019+passing',
                                                                'paper+passing', 'paper']))
def test_no_vehicle_ever_enters_an_unsafe_spot(seed, shape, upstream, on_ramp, family):
    """Random demands (steps between random rates, up to far above what the entry can
    take) on random road shapes and strategies: after every step, with the vehicles that
    entered in it, every pair is L or Y and every vehicle meets the road condition."""
    profile = {'plain': (), 'wide': WIDE, 'drop': DROP}[shape]
    times = np.linspace(0.0, 50.0, len(upstream))
    s = small_road(profile, shape != 'drop', family=family, steps=300,
                   demand={'upstream': [[t, q] for t, q in zip(times, upstream)],
                           'ramps': [] if shape == 'drop' else [[[0, on_ramp]]]})
    checks = Checks(s)
    r = open_road.run(s, seed, observers=(checks,))
    assert (r.crashes, r.road_exits, r.unsafe_pairs) == (0, 0, 0)
    assert checks.steps == 300


def _adversarial(rng, state, s, mode):
    """Nominal commands within the technical bounds: 0 uniform, 1 brake at the limit,
    2 swerve at the limit towards the nearer road edge (into a narrowing, out of the merge
    zone the wrong way), 3 full throttle towards the left, 4 full throttle straight."""
    st_ = s.strategy
    n = state.n
    fx = rng.uniform(st_.ux_min, st_.ux_max, n)
    fy = rng.uniform(-st_.uy_max, st_.uy_max, n)
    right, left = Profile.of(s.road).edges_at(state.x)
    towards = np.where(left - state.y < state.y - right, 1.0, -1.0)
    fx = np.where(mode == 1, st_.ux_min, fx)
    fy = np.where(mode == 2, st_.uy_max * towards, fy)
    fx = np.where((mode == 3) | (mode == 4), st_.ux_max, fx)
    fy = np.where(mode == 3, st_.uy_max, np.where(mode == 4, 0.0, fy))
    return fx, fy


@settings(max_examples=6, deadline=None)
@given(seed=st.integers(0, 2 ** 31 - 1), shape=st.sampled_from(['plain', 'wide', 'drop']),
       uy=st.sampled_from([1.5, 1.8]))
# braking and slowing commands hold everyone before the drop for over 400 steps (80 s);
# 9 have left by step 1200
@example(seed=2720564, shape='drop', uy=1.8)
def test_filter_keeps_the_road_under_adversarial_commands(seed, shape, uy):
    """Every vehicle's nominal command adversarial (swerving into the narrowing, braking,
    full throttle), through the numpy filter: no exit, no overlap, the invariant at every
    step, and vehicles still pass the narrowing (they stop before it, or get in)."""
    profile = {'plain': (), 'wide': WIDE, 'drop': DROP}[shape]
    s = small_road(profile, shape != 'drop', steps=1200, upstream=8000.0, on_ramp=2000.0,
                   strategy={'uy_max': uy})
    rng = np.random.default_rng(seed)
    state = {'mode': None}

    def evaluate(st_, ego=None, ring=None):
        if state['mode'] is None or rng.random() < 0.04:
            state['mode'] = rng.integers(0, 5, 4000)
        fx, fy = _adversarial(rng, st_, s, state['mode'][st_.vehicle_id % 4000])
        out = sf.apply(st_, ring, np.arange(st_.n), fx, fy, s.strategy, s.road, T)
        return Commands(fx=out.fx, fy=out.fy, changed=out.changed,
                        unsafe_pairs=out.unsafe_pairs)

    checks = Checks(s)
    r = open_road.run(s, seed, evaluate=evaluate, observers=(checks,))
    assert (r.crashes, r.road_exits, r.unsafe_pairs) == (0, 0, 0)
    assert r.left > 0


def test_kernel_matches_reference_on_open_roads():
    """The compiled kernel and the numpy reference on random states of open roads with
    every shape (vehicles across the merge zone, the widening, the narrowing), filter and
    no safety, with and without passing."""
    rng = np.random.default_rng(5)
    for profile, ramp in (((), True), (WIDE, True), (DROP, False)):
        for family in ('authors2019+passing', 'paper', 'paper+passing'):
            for safety in ('filter', 'none'):
                s = small_road(profile, ramp, family=family, strategy={'safety': safety})
                prof = Profile.of(s.road)
                for trial in range(4):
                    state = _random_open_state(rng, s, prof, int(rng.integers(5, 60)))
                    a = kernel.accelerations_fn(s.strategy, s.road, T)(state)
                    b = strategy.evaluate(state, s.strategy, s.road, T)
                    assert np.allclose(a.fx, b.fx, atol=1e-12, rtol=0)
                    assert np.allclose(a.fy, b.fy, atol=1e-12, rtol=0)
                    assert np.array_equal(a.unsafe_pairs, b.unsafe_pairs)


def _random_open_state(rng, s, prof, n):
    from tf_core.params import VEHICLE_CLASSES
    from tf_core.state import VehicleState
    classes = np.asarray(VEHICLE_CLASSES)
    kind = rng.integers(0, len(classes), size=n)
    length, width = classes[kind, 0], classes[kind, 1]
    x = rng.uniform(250.0, 650.0, size=n)
    right, left = prof.over(x - 0.5 * length, x + 0.5 * length)
    y = rng.uniform(right + 0.5 * width, left - 0.5 * width)
    return VehicleState(vehicle_id=np.arange(n, dtype=np.int64), x=x, y=y,
                        vx=rng.uniform(0.0, 36.0, n), vy=rng.uniform(-1.5, 1.5, n),
                        length=length, width=width, desired_speed=rng.uniform(25, 37, n))


def test_the_arrivals_are_seeded_and_independent():
    """The same seed gives the same arrivals; the upstream's do not change when a ramp is
    added; their mean follows the demand (Poisson, 5 sigma)."""
    s = small_road(steps=3000, upstream=3600.0)
    a, b = boundaries(s, 4, 3000), boundaries(s, 4, 3000)
    assert np.array_equal(a[0].step, b[0].step) and np.array_equal(a[1].length, b[1].length)
    alone = boundaries(small_road(ramp=False, steps=3000, upstream=3600.0), 4, 3000)
    assert np.array_equal(alone[0].step, a[0].step)
    assert abs(a[0].step.size - 600) < 5 * np.sqrt(600)               # 3600 veh/h, 600 s
    assert abs(a[1].step.size - 200) < 5 * np.sqrt(200)               # 1200 veh/h
    assert set(np.round(a[0].length, 2)) <= {3.2, 3.9, 4.25, 4.55, 4.6}    # authors2019


def test_ring_scenarios_are_refused():
    with pytest.raises(ParameterError, match='road.kind'):
        open_road.run(load_scenario('nominal_nudging'), 1, steps=5)


def test_stepper_reports_who_left_and_entered():
    """OpenRoad.step, the world node's loop: each step's Change names exactly the ids that
    left and entered, the state stays in order of id, and the stepper's run is run()'s."""
    s = small_road(steps=400)
    road = open_road.OpenRoad(s, 4)
    evaluate = kernel.accelerations_fn(s.strategy, s.road, T)
    seen_left = seen_entered = 0
    while road.k < road.steps:
        before = set(road.state.vehicle_id.tolist())
        change = road.step(evaluate(road.state, ring=road.ring) if road.state.n else None)
        after = road.state.vehicle_id
        assert np.all(np.diff(after) > 0)
        assert set(after.tolist()) == (before - set(change.left.tolist())) | set(
            change.entered.tolist())
        assert before.isdisjoint(change.entered.tolist())
        assert set(change.left.tolist()) <= before
        seen_left += change.left.size
        seen_entered += change.entered.size
    r, batch = road.result(), open_road.run(s, 4)
    assert seen_entered == sum(r.entered) > 0 and seen_left == r.left > 0
    assert (r.left, r.present, r.vehicle_steps, r.flow_veh_h) == (
        batch.left, batch.present, batch.vehicle_steps, batch.flow_veh_h)
    assert r.ledger.exit == batch.ledger.exit
