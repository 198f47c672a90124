"""Neighbour selection (4.E): the ring's wrap, Delta, the n^rp strongest, ties by id, and
results that do not depend on which ego vehicles are computed together."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tf_core.model import forces, strategy
from tf_core.params import Road, Strategy
from tf_core.road.neighbours import RingOrder, ring_index, ring_offset

from .helpers import ROAD_LENGTH, T, make_state, random_state


def _chosen(inter, row=0, ids=None):
    """{vehicle position (or id): magnitude} of the chosen neighbours of one ego row."""
    out = {}
    for c in range(inter.index.shape[1]):
        if inter.chosen[row, c]:
            key = int(inter.index[row, c]) if ids is None else int(ids[inter.index[row, c]])
            out[key] = float(inter.magnitude[row, c])
    return out


@settings(max_examples=300, deadline=None)
@given(st.integers(1, 10_000), st.data())
def test_ring_index_is_the_remainder_of_a_step_from_a_place(n, data):
    """ring_index(q, n) is q % n for every q a scan reaches from a place (-n < q < 2 n)."""
    q = data.draw(st.integers(-n + 1, 2 * n - 1))
    assert ring_index(q, n) == q % n


@settings(max_examples=300, deadline=None)
@given(st.floats(0.0, 1000.0, exclude_max=True), st.floats(0.0, 1000.0, exclude_max=True))
def test_ring_offset_of_two_positions_is_numpys_mod(a, b):
    """ring_offset of the difference of two positions in [0, L) is np.mod's, to the bit."""
    assert ring_offset(a - b, 1000.0) == np.mod(a - b, 1000.0)


def test_repulsion_across_the_wrap():
    """i at x = 998 is repelled by j at x = 3, 5 m ahead across x = L; j is nudged by i.
    k at x = 500 is 498 m away from both: beyond Delta = 450 m."""
    state = make_state([998.0, 3.0, 500.0], [5.0, 5.0, 5.0], vx=[25.0, 20.0, 20.0])
    ring = RingOrder.of(state.x)
    s = Strategy()
    rep = forces.repulsion(state, ring, np.array([0, 1, 2]), s, ROAD_LENGTH)
    assert _chosen(rep, 0) == {1: pytest.approx(1.0)}
    c = int(np.flatnonzero(rep.chosen[0])[0])
    assert rep.distance[0, c] == pytest.approx(5.0)
    fx, fy = rep.total()
    assert fx[0] == pytest.approx(-1.0)       # straight back, same y
    assert fy[0] == 0.0
    assert _chosen(rep, 1) == {} and _chosen(rep, 2) == {}
    ng = forces.nudging(state, ring, np.array([0, 1, 2]), s, ROAD_LENGTH)
    assert _chosen(ng, 1) == {0: pytest.approx(1.0)}
    assert _chosen(ng, 0) == {} and _chosen(ng, 2) == {}
    assert ng.total()[0][1] == pytest.approx(1.0)


@pytest.mark.parametrize('x_i, x_j', [(999.9, 0.0), (0.0, 4.0), (996.0, 0.0), (990.0, 998.0)])
def test_wrap_gives_the_same_force_as_no_wrap(x_i, x_j):
    """Shifting both vehicles along the ring (so that the pair straddles x = 0 or not)
    leaves the repulsion unchanged."""
    s = Strategy()
    gap = (x_j - x_i) % ROAD_LENGTH
    ref = make_state([100.0, 100.0 + gap], [5.0, 6.0], vx=[25.0, 18.0])
    wrapped = make_state([x_i, x_j], [5.0, 6.0], vx=[25.0, 18.0])
    out = []
    for state in (ref, wrapped):
        rep = forces.repulsion(state, RingOrder.of(state.x), np.array([0]), s, ROAD_LENGTH)
        out.append(rep.total())
    assert out[0][0][0] < 0.0
    assert out[1][0][0] == pytest.approx(out[0][0][0], rel=1e-9)
    assert out[1][1][0] == pytest.approx(out[0][1][0], rel=1e-9)


def test_interaction_range_cuts_candidates():
    """Delta = 15 m: a leader whose aura covers i (magnitude 1 at 20 m) is ignored at 20 m,
    counted at exactly 15 m ('within Delta' is closed) and at 10 m."""
    s = Strategy(interaction_range=15.0)
    for gap, expected in ((20.0, {}), (15.0, {1: 1.0}), (10.0, {1: 1.0})):
        state = make_state([100.0, 100.0 + gap], [5.0, 5.0], vx=[25.0, 20.0])
        ring = RingOrder.of(state.x)
        rep = forces.repulsion(state, ring, np.array([0]), s, ROAD_LENGTH)
        assert _chosen(rep) == expected
        ng = forces.nudging(state, ring, np.array([1]), s, ROAD_LENGTH)
        assert _chosen(ng) == ({0: 1.0} if expected else {})
        # ... and with the default Delta = 450 m all three interact
        rep = forces.repulsion(state, ring, np.array([0]), Strategy(), ROAD_LENGTH)
        assert _chosen(rep) == {1: 1.0}


def _strength_ladder(n_rp):
    """Ego 0 at (100, 5) with v_y = 1 (so L_y = 0.25 with every leader at v_y = 0) and five
    leaders 8..40 m ahead, all in the x-flat part (|dx| <= 48.725), at lateral offsets giving
    H_y = 1 - (|dy| - 1.8) / 0.25 = 0.2, 0.4, 0.6, 0.8, 1.0: the farthest is strongest."""
    offsets = [2.0, 1.95, 1.9, 1.85, 1.8]
    x = [100.0] + [100.0 + 8.0 * (k + 1) for k in range(5)]
    y = [5.0] + [5.0 + d for d in offsets]
    state = make_state(x, y, vx=[25.0] + [20.0] * 5, vy=[1.0] + [0.0] * 5)
    rep = forces.repulsion(state, RingOrder.of(state.x), np.array([0]),
                           Strategy(n_rp=n_rp), ROAD_LENGTH)
    return rep


def test_at_most_n_rp_strongest_are_chosen():
    rep = _strength_ladder(n_rp=3)
    assert _chosen(rep) == {5: pytest.approx(1.0), 4: pytest.approx(0.8),
                            3: pytest.approx(0.6)}
    # strongest first, so the sum order does not depend on the window's layout
    mags = rep.magnitude[0][rep.chosen[0]]
    assert list(mags) == sorted(mags, reverse=True)
    assert _chosen(_strength_ladder(n_rp=6)) == {5: pytest.approx(1.0), 4: pytest.approx(0.8),
                                                 3: pytest.approx(0.6), 2: pytest.approx(0.4),
                                                 1: pytest.approx(0.2)}
    assert _chosen(_strength_ladder(n_rp=0)) == {}


def test_ties_broken_by_smaller_id():
    """Three leaders at 10, 20, 30 m, same lane, all with Pi = 1; ids chosen so that the
    farthest has the smallest id. n_rp = 2 keeps ids 1 and 3, whatever their order."""
    ids = [5, 9, 3, 1]
    state = make_state([100.0, 110.0, 120.0, 130.0], 5.0, vx=[25.0, 20.0, 20.0, 20.0],
                       ids=ids)
    rep = forces.repulsion(state, RingOrder.of(state.x), np.array([0]), Strategy(n_rp=2),
                           ROAD_LENGTH)
    assert _chosen(rep, ids=state.vehicle_id) == {1: 1.0, 3: 1.0}
    # the same with the arrays shuffled
    perm = np.array([2, 0, 3, 1])
    shuffled = state.take(perm)
    ego = np.array([int(np.flatnonzero(shuffled.vehicle_id == 5)[0])])
    rep = forces.repulsion(shuffled, RingOrder.of(shuffled.x), ego, Strategy(n_rp=2),
                           ROAD_LENGTH)
    assert _chosen(rep, ids=shuffled.vehicle_id) == {1: 1.0, 3: 1.0}


def test_nudging_ties_broken_by_smaller_id():
    ids = [4, 2, 8, 6]
    # ego (id 4) ahead of three followers at 10, 20, 30 m that all see it at Pi = 1
    state = make_state([130.0, 100.0, 110.0, 120.0], 5.0, vx=[20.0, 25.0, 25.0, 25.0],
                       ids=ids)
    ng = forces.nudging(state, RingOrder.of(state.x), np.array([0]), Strategy(n_ng=2),
                        ROAD_LENGTH)
    assert _chosen(ng, ids=state.vehicle_id) == {2: 1.0, 6: 1.0}


STRATEGIES = [Strategy(), Strategy(safety='none'), Strategy(safety='filter'),
              Strategy(n_ng=0, gamma_x=0.0, gamma_y=0.0, c_x_ca=3.0),
              Strategy(n_rp=2, n_ng=1, interaction_range=60.0)]


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(2, 40), span=st.floats(30.0, 400.0),
       which=st.integers(0, len(STRATEGIES) - 1))
def test_ego_subset_is_bit_for_bit(seed, n, span, which):
    """accelerations(state, ego=[i]) is the i-th entry of the full call, bit for bit, and
    so is any subset (a CAV node computes only itself)."""
    rng = np.random.default_rng(seed)
    state = random_state(rng, n, span=span)
    s, road = STRATEGIES[which], Road()
    fx, fy = strategy.accelerations(state, s, road, T)
    assert np.all(np.isfinite(fx)) and np.all(np.isfinite(fy))
    for i in rng.choice(n, size=min(n, 6), replace=False):
        gx, gy = strategy.accelerations(state, s, road, T, ego=[int(i)])
        assert gx.tobytes() == fx[[i]].tobytes()
        assert gy.tobytes() == fy[[i]].tobytes()
    sub = np.sort(rng.choice(n, size=rng.integers(1, n + 1), replace=False))
    gx, gy = strategy.accelerations(state, s, road, T, ego=sub)
    assert gx.tobytes() == fx[sub].tobytes()
    assert gy.tobytes() == fy[sub].tobytes()


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(2, 40), span=st.floats(30.0, 400.0))
def test_array_order_does_not_matter(seed, n, span):
    """Permuting the state's arrays permutes the accelerations, bit for bit (V2V beacons
    arrive in any order)."""
    rng = np.random.default_rng(seed)
    state = random_state(rng, n, span=span)
    perm = rng.permutation(n)
    s, road = Strategy(), Road()
    fx, fy = strategy.accelerations(state, s, road, T)
    px, py = strategy.accelerations(state.take(perm), s, road, T)
    assert px.tobytes() == fx[perm].tobytes()
    assert py.tobytes() == fy[perm].tobytes()
