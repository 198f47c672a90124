"""The human driver (model/human.py): each term on hand-computed values, lane keeping,
MOBIL's choices, and lane changes that never start unsafe."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from tf_core.model import human
from tf_core.params import Traffic
from tf_core.road.neighbours import RingOrder

P = human.coefficients(Traffic())
L = 1000.0
REACH = 450.0


def test_idm_on_hand_computed_values():
    """a = 0.73, b = 1.67, T = 1.6 s, s0 = 2 m, delta = 4 (Traffic's defaults)."""
    # free road: a [1 - (v / v0)^4]
    assert human.idm(0.0, 30.0, np.inf, 0.0, P) == 0.73
    assert math.isclose(human.idm(15.0, 30.0, np.inf, 0.0, P), 0.73 * (1 - 0.0625))
    assert human.idm(30.0, 30.0, np.inf, 0.0, P) == 0.0
    # v = 20, v0 = 30, s = 30 m, dv = 2 m/s: s* = 2 + 32 + 40 / (2 sqrt(1.2191)) = 52.114 m,
    # a = 0.73 (1 - 0.19753 - (52.114 / 30)^2) = -1.6171 m/s^2
    assert math.isclose(human.idm(20.0, 30.0, 30.0, 2.0, P), -1.6171, abs_tol=2e-4)
    # a leader pulling away much faster: s* = s0 (the max(0, .) of s*)
    assert math.isclose(human.idm(10.0, 30.0, 20.0, -50.0, P),
                        0.73 * (1 - (1 / 3) ** 4 - (2 / 20) ** 2))


def test_lanes():
    assert human.lane_count(10.2, 3.4) == 3
    assert human.lane_count(11.9, 3.4) == 3
    assert human.lane_count(3.0, 3.4) == 1
    assert [human.lane_centre(k, 3.4) for k in range(3)] == [1.7, 5.1, 3.4 * 2.5]


def _frame(x, y, vx=20.0, vy=0.0, length=4.5, width=1.8):
    x = np.asarray(x, dtype=float)
    n = x.size

    def arr(v):
        return np.broadcast_to(np.asarray(v, dtype=float), (n,)).copy()

    ring = RingOrder.of(x)
    seen = human.frame(x, arr(y), arr(vx), arr(vy), arr(length), arr(width), ring.order)
    return seen, ring.rank.astype(np.int64)


def test_the_leader_is_the_nearest_vehicle_whose_body_overlaps():
    # the ego at x = 100 on lane 1 (y 5.1); ahead: one on lane 2 (no), one between lanes
    # 1 and 2 at y 6.8 (|dy| = 1.7 < 1.8: it overlaps), one on lane 1 farther on
    seen, rank = _frame([100.0, 120.0, 140.0, 160.0], [5.1, 8.5, 6.8, 5.1])
    lead, gap, foll, gap_b = human.neighbours(rank[0], *seen[[0, 1, 3, 4, 5]], 100.0, 5.1,
                                              4.5, 1.8, L, REACH, seen[4].max())
    assert lead == rank[2] and math.isclose(gap, 40.0 - 4.5)
    assert foll == -1 and gap_b == np.inf
    # one just touching (|dy| = w) does not overlap
    seen, rank = _frame([100.0, 140.0], [5.1, 6.9])
    lead, gap, _, _ = human.neighbours(rank[0], *seen[[0, 1, 3, 4, 5]], 100.0, 5.1, 4.5,
                                       1.8, L, REACH, seen[4].max())
    assert lead == -1 and gap == np.inf


def test_the_leader_and_follower_are_the_nearest_by_bumper_not_by_centre():
    """A 17 m truck whose centre lies 2 m beyond a car's reaches 4.25 m closer: it is the
    leader (gap 3.25 m, the car's 7.5 m); the same behind."""
    seen, rank = _frame([100.0, 112.0, 114.0, 88.0, 86.0], 5.1,
                        length=[4.5, 4.5, 17.0, 4.5, 17.0])
    lead, gap, foll, gap_b = human.neighbours(rank[0], *seen[[0, 1, 3, 4, 5]], 100.0, 5.1,
                                              4.5, 1.8, L, REACH, seen[4].max())
    assert (lead, foll) == (rank[2], rank[4])
    assert math.isclose(gap, 3.25) and math.isclose(gap_b, 3.25)


def test_a_vehicle_moving_into_the_band_counts():
    """On lane 2, moving right at 1 m/s: within SWEEP (2 s) it covers lane 1's band."""
    seen, rank = _frame([100.0, 130.0], [5.1, 8.5], vy=[0.0, -1.0])
    lead, gap, _, _ = human.neighbours(rank[0], *seen[[0, 1, 3, 4, 5]], 100.0, 5.1, 4.5,
                                       1.8, L, REACH, seen[4].max())
    assert lead == rank[1] and math.isclose(gap, 25.5)
    seen, rank = _frame([100.0, 130.0], [5.1, 8.5], vy=[0.0, 0.0])
    assert human.neighbours(rank[0], *seen[[0, 1, 3, 4, 5]], 100.0, 5.1, 4.5, 1.8, L,
                            REACH, seen[4].max())[0] == -1


def _commands(x, y, vx, vd, lane, vy=0.0, width=1.8, humans=None, errors=0.0):
    x = np.asarray(x, dtype=float)
    n = x.size
    seen, rank = _frame(x, y, vx, vy, width=width)
    y = np.broadcast_to(np.asarray(y, dtype=float), (n,)).copy()
    vx = np.broadcast_to(np.asarray(vx, dtype=float), (n,)).copy()
    vys = np.broadcast_to(np.asarray(vy, dtype=float), (n,)).copy()
    vd = np.broadcast_to(np.asarray(vd, dtype=float), (n,)).copy()
    lanes = np.asarray(lane, dtype=np.int64).copy()
    err = np.full(n, errors)
    fx, fy = np.zeros(n), np.zeros(n)
    who = np.arange(n, dtype=np.int64) if humans is None else np.asarray(humans, np.int64)
    order = np.argsort(rank)
    limits = np.array([[4.5] * n, [2.0] * n])
    human.commands(seen, rank, vd[order], y, vx, vys, vd, who, lanes, err, err.copy(), P, L,
                   10.2, REACH, limits, 1.5, 0.3, 0.2, fx, fy)
    return fx, fy, lanes


def test_a_human_stuck_behind_a_slow_leader_changes_to_a_free_lane():
    """Lane 1, a leader at 10 m/s 30 m ahead; lanes 0 and 2 free: it changes (to the
    right: the keep-right bias), and starts moving there at once."""
    fx, fy, lanes = _commands([100.0, 134.5], [5.1, 5.1], [25.0, 10.0], [30.0, 10.0],
                              [1, 1], humans=[0])
    assert lanes[0] == 0
    assert fy[0] < 0.0
    # its IDM still brakes for the slow leader
    assert fx[0] < 0.0


def test_no_lane_change_in_front_of_a_fast_follower():
    """As above, but lanes 0 and 2 each hold a vehicle at 35 m/s 8 m behind: a change
    would make it brake harder than b_safe (or lose s0): the human stays."""
    fx, fy, lanes = _commands([100.0, 134.5, 87.5, 87.5], [5.1, 5.1, 1.7, 8.5],
                              [25.0, 10.0, 35.0, 35.0], [30.0, 10.0, 35.0, 35.0],
                              [1, 1, 0, 2], humans=[0])
    assert lanes[0] == 1
    assert fy[0] == 0.0


def test_keep_right_on_a_free_road():
    fx, fy, lanes = _commands([100.0], [8.5], [25.0], [30.0], [2])
    assert lanes[0] == 1
    fx, fy, lanes = _commands([100.0], [1.7], [25.0], [30.0], [0])
    assert lanes[0] == 0 and fy[0] == 0.0


def test_lane_keeping_arrives_at_the_centre_without_overshoot():
    """A human 1.2 m off its lane's centre, driving at 20 m/s on an empty road, moves onto
    the centre at most at lateral_speed and never past it."""
    y, vy, t = 2.9, 0.0, 0.2
    ys = []
    for _ in range(100):
        vy_to = human.lateral_speed(y, 1.7, P, t)
        uy = min(max((vy_to - vy) / t, -1.5), 1.5)
        vy = vy + uy * t
        y = y + vy * t
        ys.append(y)
        assert abs(vy) <= P[human.LAT_SPEED] + 1e-12
    assert min(ys) >= 1.7 - 1e-12
    assert abs(ys[-1] - 1.7) < human.LANE_TOL


def test_the_errors_are_unit_variance_wiener_processes():
    rng = np.random.default_rng(3)
    e_s, e_r = np.zeros(4000), np.zeros(4000)
    for _ in range(500):                            # 100 s: five correlation times
        human.advance_errors(e_s, e_r, rng, 0.2, 20.0)
    assert abs(e_s.var() - (1 - math.exp(-2 * 100 / 20))) < 0.06
    assert abs(e_r.mean()) < 0.06
    # one step's correlation is exp(-T / tau)
    before = e_s.copy()
    human.advance_errors(e_s, e_r, rng, 0.2, 20.0)
    assert abs(np.corrcoef(before, e_s)[0, 1] - math.exp(-0.01)) < 0.01


@settings(max_examples=200, deadline=None)
@given(seed=st.integers(0, 2 ** 32 - 1), n=st.integers(2, 14))
def test_lane_changes_never_start_unsafe(seed, n):
    """Random frames of vehicles on the three lanes (and between them): whenever a human
    on its lane starts a change, the target band (its body there, ROOM_MARGIN wider on
    each side) holds, by a brute-force look at the frame, no vehicle within s0 of its body
    ahead or behind, and the new follower's IDM (without errors) at the gap it will have
    at the change's end brakes at most at b_safe."""
    rng = np.random.default_rng(seed)
    x = np.sort(rng.uniform(0.0, 160.0, n))
    lane = rng.integers(0, 3, n)
    y = 3.4 * (lane + 0.5) + np.where(rng.random(n) < 0.2, rng.uniform(-1.7, 1.7, n), 0.0)
    vx = rng.uniform(0.0, 35.0, n)
    vd = rng.uniform(25.0, 35.0, n)
    vy = np.where(rng.random(n) < 0.2, rng.uniform(-1.0, 1.0, n), 0.0)
    ego = int(rng.integers(0, n))
    y[ego] = 3.4 * (lane[ego] + 0.5)
    vy[ego] = 0.0
    x = np.unique(x)
    if x.size != n:
        return
    _, _, lanes = _commands(x, y, vx, vd, lane, vy=vy, humans=[ego],
                            errors=rng.normal(size=1)[0])
    if lanes[ego] == lane[ego]:
        return
    y_c = 3.4 * (lanes[ego] + 0.5)
    s0, b_safe = P[human.JAM_GAP], P[human.SAFE]
    span_t = min(abs(y_c - y[ego]) / max(min(1.0, 0.3 * vx[ego]), 0.1), 10.0)
    # the target band: the ego's body there with ROOM_MARGIN on each side (what a human
    # takes into account before it moves; docs/mixed_traffic.md)
    half = 0.9 + human.ROOM_MARGIN

    def in_band(j):
        return (min(y[j], y[j] + 2.0 * vy[j]) - 0.9 < y_c + half
                and max(y[j], y[j] + 2.0 * vy[j]) + 0.9 > y_c - half)
    for j in range(n):
        if j != ego and in_band(j):
            assert abs(x[j] - x[ego]) - 4.5 >= P[human.JAM_GAP]
    # the nearest vehicle behind in the target band: its gap at the change's end
    behind = [j for j in range(n) if j != ego and x[j] < x[ego] and in_band(j)]
    if behind:
        f = max(behind, key=lambda j: x[j])
        ends = x[ego] - x[f] - 4.5 - max(0.0, vx[f] - vx[ego]) * span_t
        assert ends >= s0
        assert human.idm(vx[f], vd[f], ends, vx[f] - vx[ego], P) >= -b_safe


def test_a_change_that_loses_its_room_goes_back_or_holds():
    """A human between lanes 1 and 2 (y 6.8) moving down towards lane 1 at 0.5 m/s, a car
    alongside in lane 1: it goes back to lane 2; with a car alongside in lane 2 as well it
    holds its lateral place (brakes its lateral speed), keeping its target."""
    x, v = [100.0, 101.0, 99.0], [20.0, 20.0, 20.0]
    _, fy, lanes = _commands(x[:2], [6.8, 5.1], v[:2], 30.0, [1, 1], vy=[-0.5, 0.0],
                             humans=[0])
    assert lanes[0] == 2 and fy[0] > 0.0
    _, fy, lanes = _commands(x, [6.8, 5.1, 8.5], v, 30.0, [1, 1, 2], vy=[-0.5, 0.0, 0.0],
                             humans=[0])
    assert lanes[0] == 1
    assert fy[0] == 1.5                       # -v_y / T = 2.5, at most u_y^b
