"""Who caused each crash of a mixed run (docs/mixed_traffic.md, "Crashes by cause").

A crash is a pair that overlaps at step k and did not at k - 1 (the events the
:class:`tf_core.safety.monitor.SafetyMonitor` counts). Its cause, from the last
``LOOK_BACK_S`` seconds of states:

* a human of the pair whose lateral speed towards the other grew in that time, in a step
  where the two were not longitudinally safe (they relied on their lateral gap): it left
  the worst case the CAVs' filter takes it at (docs/safety.md, "Human drivers", the
  premise of Lemma 7);
* else, the two came into each other's band (their lateral extents overlapping) within
  that time while the follower could not stop behind the leader (the pair not
  longitudinally safe): the one that moved sideways towards the other more in the step
  they did (it cut in, or side-swiped);
* else (they shared a band all that time, or came into it with room to stop): the
  follower, which did not keep its distance (a rear-end crash).
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np

from ..road.neighbours import RingOrder, ring_offset
from ..safety.monitor import overlapping_pairs
from ..safety.stopping import human_stopping_distance, stopping_distance
from ..state import Commands, VehicleState

# s: how long ago a move into the other's band still makes the mover the cause: longer
# than any vehicle brakes for (from 40 m/s, the emergency vehicles' desired speed, at a
# truck's 3.5 m/s^2: 11.4 s), so that a crash at the end of the braking a cut-in forced is
# still the cut-in's.
LOOK_BACK_S = 12.0
# m/s: the least growth of a lateral speed that counts (far above rounding).
SPEED_TOL = 1e-6


@dataclass(frozen=True)
class Limits:
    """What the longitudinal safety of a pair takes (docs/safety.md): b, m/s^2 (-u_x^b-),
    a human follower's reaction time (s) and acceleration during it (m/s^2, u_x^b+), the
    time step T, s, and each vehicle's own braking and acceleration limits ((2, n), m/s^2:
    a truck's are lower; None: b and u_x^b+ for all), which a follower brakes and
    accelerates at, as the kernel takes it."""

    brake: float
    reaction: float
    accel: float
    time_step: float
    own: np.ndarray | None = None

    def follower(self, f: int) -> tuple[float, float]:
        """(braking, acceleration) limits of vehicle f as a follower, m/s^2."""
        if self.own is None:
            return self.brake, self.accel
        return float(self.own[0, f]), float(self.own[1, f])


def _long_safe(state: VehicleState, a: int, b: int, road_length: float, human: np.ndarray,
               lim: Limits) -> bool:
    """Whether the pair is longitudinally safe: the follower (a human at its worst case)
    can stop behind the leader, both braking as the backup does."""
    d = ring_offset(state.x[b] - state.x[a], road_length)
    f, lead = (a, b) if d < 0.5 * road_length else (b, a)
    d = min(d, road_length - d)
    gap = d - 0.5 * (state.length[a] + state.length[b])
    if gap < 0.0:
        return False
    t, v = lim.time_step, float(state.vx[f])
    brake, accel = lim.follower(f)
    if human[f]:
        need = float(human_stopping_distance(v, accel, brake, lim.reaction, t))
    else:
        need = float(stopping_distance(v, brake, t))
    return need <= gap + float(stopping_distance(float(state.vx[lead]), lim.brake, t))


def _swerved(history: list[VehicleState], h: int, o: int, road_length: float,
             human: np.ndarray, lim: Limits) -> bool:
    """Whether human h's lateral speed towards o grew in a step of ``history`` in which the
    two were not longitudinally safe."""
    for before, after in zip(history, history[1:]):
        side = np.sign(before.y[o] - before.y[h])
        if (side * after.vy[h] > max(side * before.vy[h], 0.0) + SPEED_TOL
                and not _long_safe(before, h, o, road_length, human, lim)):
            return True
    return False


def cause(history: list[VehicleState], a: int, b: int, road_length: float,
          human: np.ndarray | None = None, lim: Limits | None = None) -> int:
    """The position (a or b) of the vehicle that caused the crash of a and b at the last
    state of ``history`` (oldest first; one state per step, positions stable: on the ring a
    vehicle's id is its position); ``human``: (n,) bool, the human drivers, and ``lim`` the
    limits of their worst case (None: the band rule alone, any entry a cut-in)."""
    if human is not None and lim is not None:
        for h, o in ((a, b), (b, a)):
            if human[h] and not human[o] and _swerved(history, h, o, road_length, human,
                                                      lim):
                return h
    band = 0.5 * (history[-1].width[a] + history[-1].width[b])
    for m in range(len(history) - 2, -1, -1):
        before, after = history[m], history[m + 1]
        if abs(before.y[a] - before.y[b]) >= band:
            # they came into each other's band from m to m + 1; where the follower could
            # still stop behind the leader at m, when the move was decided (Lemma 6's
            # condition), that was no cut-in: the follower's crash
            if (lim is not None and _long_safe(before, a, b, road_length, human, lim)):
                break
            side = np.sign(before.y[b] - before.y[a])
            move_a = side * (after.y[a] - before.y[a])
            move_b = -side * (after.y[b] - before.y[b])
            return a if move_a >= move_b else b
    last = history[-2] if len(history) > 1 else history[-1]
    b_ahead = ring_offset(last.x[b] - last.x[a], road_length) < 0.5 * road_length
    return a if b_ahead else b


class CrashCauses:
    """Observer: the crashes of a run, by the kind of vehicle that caused them.

    Args:
        first: the state at step 0.
        human: (n,) bool, the human-driven vehicles (positions of the states).
        road_length: L, m.
        lim: the limits of the humans' worst case (:class:`Limits`).
    """

    def __init__(self, first: VehicleState, human: np.ndarray, road_length: float,
                 lim: Limits) -> None:
        self.human = np.asarray(human, dtype=bool)
        self.lim = lim
        time_step = lim.time_step
        self.road_length = road_length
        self.history: deque = deque([first],
                                    maxlen=int(round(LOOK_BACK_S / time_step)) + 2)
        self.pairs = overlapping_pairs(first, road_length)
        self.by_cav = 0
        self.by_human = 0

    def on_step(self, k: int, old: VehicleState, commands: Commands, new: VehicleState,
                ring: RingOrder) -> None:
        self.history.append(new)
        pairs = overlapping_pairs(new, self.road_length, ring)
        for a, b in sorted(pairs - self.pairs):
            who = cause(list(self.history), a, b, self.road_length, self.human, self.lim)
            if self.human[who]:
                self.by_human += 1
            else:
                self.by_cav += 1
        self.pairs = pairs
