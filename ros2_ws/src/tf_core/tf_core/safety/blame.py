"""Who caused each crash of a mixed run (docs/mixed_traffic.md, "Crashes by cause").

A crash is a pair that overlaps at step k and did not at k - 1 (the events the
:class:`tf_core.safety.monitor.SafetyMonitor` counts). Its cause, from the last
``LOOK_BACK_S`` seconds of states:

* the two came into each other's band (their lateral extents overlapping) within that
  time: the one that moved sideways towards the other more in the step they did (it cut
  in, or side-swiped);
* they shared a band all that time: the follower, which did not keep its distance (a
  rear-end crash).
"""

from __future__ import annotations

from collections import deque

import numpy as np

from ..road.neighbours import RingOrder, ring_offset
from ..safety.monitor import overlapping_pairs
from ..state import Commands, VehicleState

# s: how long ago a move into the other's band still makes the mover the cause.
LOOK_BACK_S = 3.0


def cause(history: list[VehicleState], a: int, b: int, road_length: float) -> int:
    """The position (a or b) of the vehicle that caused the crash of a and b at the last
    state of ``history`` (oldest first; one state per step, positions stable: on the ring a
    vehicle's id is its position)."""
    band = 0.5 * (history[-1].width[a] + history[-1].width[b])
    for m in range(len(history) - 2, -1, -1):
        before, after = history[m], history[m + 1]
        if abs(before.y[a] - before.y[b]) >= band:
            # they came into each other's band from m to m + 1: who moved towards the other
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
        time_step: T, s.
    """

    def __init__(self, first: VehicleState, human: np.ndarray, road_length: float,
                 time_step: float) -> None:
        self.human = np.asarray(human, dtype=bool)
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
            who = cause(list(self.history), a, b, self.road_length)
            if self.human[who]:
                self.by_human += 1
            else:
                self.by_cav += 1
        self.pairs = pairs
