"""The lock-step barrier of the world: which commands count for a step, and when to stop
waiting. Pure Python (no ROS), so every rule is unit-testable; the world node is a thin
adapter around it.

Policy (the world never integrates step k -> k+1 before one of these holds):

1. Every live vehicle's command for step k has been accepted. This is the normal case.
2. Step timeout (``step_timeout_s``, wall time since the frame of step k was sent, or
   re-sent) with commands still missing: the world re-sends the BeaconFrame of step k
   (counted in ``frame_resends``) and waits again, up to ``max_resends`` times.
3. After ``max_resends`` resends and one more timeout: the missing vehicles get the
   fallback command (:func:`fallback_command`; counted per vehicle in
   ``fallback_commands``, status FALLBACK in that step's WorldState) and the step is
   integrated. The world logs the ids that fell back.
4. Removal: a vehicle that fell back in ``drop_after`` consecutive steps (its process died,
   or its host is cut off) is dropped from the barrier: the world no longer waits for it,
   it gets the fallback command every step (counted in ``fallback_commands``, status
   FALLBACK) and its id is released (counted in ``dropped``, logged). A command of it for
   the current step re-admits it (``rejoined``, logged), from its old sender or from a new
   one (a restarted vehicle process); so does a late one, for a step already integrated:
   its process is alive but fell behind, and a world that no longer waits for it runs
   ahead of every answer it sends (with every vehicle dropped, as fast as it can), so from
   the current step on the world waits for it again, with ``drop_after`` misses to go.
   ``drop_after`` = 0 never drops (every step then waits ``(max_resends + 1) x
   step_timeout_s`` for it).

Startup (step 0) is a handshake, not a timeout policy: the frame of step 0 is repeated every
``startup_repeat_s`` (not counted as resends) until all vehicles answered; after
``startup_timeout_s`` the run fails with the list of missing vehicle ids. Vehicles answer
every repeat, so the second and later answers for step 0 (whether they arrive before or
after step 0 is integrated) are counted in ``startup_repeats`` only, not as duplicates or
late commands: they are the handshake, not faults.

What is accepted, for the step k being collected (each rejection counted by reason;
rejected commands are never applied):

- ``step < k``: LATE (counted in ``late``; its step has been integrated already), unless
  it is a second answer to a frame that was re-sent (below).
- ``step > k``: WRONG_STEP (rejected).
- unknown ``vehicle_id``: UNKNOWN_VEHICLE (rejected).
- NaN or infinite ``ax``/``ay``: NON_FINITE (rejected; the vehicle may still answer).
- a second command for the same vehicle and step: DUPLICATE (rejected; the first stays),
  unless the step's frame was re-sent: a healthy vehicle answers the re-sent frame again
  (its first answer may have been lost), so a second answer to a re-sent frame, before or
  after its step was integrated, is RESEND_ANSWER, counted in ``resend_answers`` only, as
  the answers to the startup repeats are: the protocol, not a fault.
- a command for a known vehicle from another sender than the first one that commanded it:
  :class:`DuplicateVehicleError` (two nodes claim one vehicle id; the run fails).
"""

from __future__ import annotations

import enum
import math
import time
from dataclasses import dataclass, fields
from typing import Callable, Iterable

import numpy as np

from tf_core.safety.stopping import backup_lateral, backup_longitudinal

FALLBACKS = ('brake', 'coast')


class Verdict(enum.Enum):
    """What became of one offered command."""

    ACCEPTED = 'accepted'
    LATE = 'late'
    WRONG_STEP = 'wrong_step'
    DUPLICATE = 'duplicate'
    NON_FINITE = 'non_finite'
    UNKNOWN_VEHICLE = 'unknown_vehicle'
    RESEND_ANSWER = 'resend_answer'


class Action(enum.Enum):
    """What the world must do now (answer of :meth:`LockStep.poll`)."""

    WAIT = 'wait'              # keep waiting (or: the step is complete, integrate it)
    RESEND = 'resend'          # re-send the current frame
    FALLBACK = 'fallback'      # give up on the missing vehicles: fallback commands
    FAIL = 'fail'              # startup timed out: the run fails


class DuplicateVehicleError(RuntimeError):
    """Two senders command the same vehicle id."""

    def __init__(self, vehicle_id: int, first: str, second: str) -> None:
        super().__init__(f'duplicate vehicle id {vehicle_id}: commanded by {first!r} and by '
                         f'{second!r} (two nodes claim one vehicle; vehicle ids must be '
                         'unique across hosts)')
        self.vehicle_id, self.first, self.second = vehicle_id, first, second


@dataclass(frozen=True)
class Policy:
    """Timeouts and fallback of the barrier (see the module docstring).

    Attributes:
        step_timeout_s: wall seconds to wait for a step's commands before re-sending.
        max_resends: re-sends of one step's frame before the fallback applies (>= 0).
        fallback: 'brake' (strongest admissible deceleration, lateral speed to 0) or
            'coast' (zero accelerations).
        startup_timeout_s: wall seconds for all vehicles to answer step 0.
        startup_repeat_s: period of the repeated step-0 frame during startup.
    """

    step_timeout_s: float = 2.0
    max_resends: int = 3
    fallback: str = 'brake'
    startup_timeout_s: float = 60.0
    startup_repeat_s: float = 1.0
    drop_after: int = 3

    def __post_init__(self) -> None:
        for name in ('step_timeout_s', 'startup_timeout_s', 'startup_repeat_s'):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f'{name}={v!r} is invalid: accepted range is > 0 s')
        if not (isinstance(self.max_resends, int) and self.max_resends >= 0):
            raise ValueError(f'max_resends={self.max_resends!r} is invalid: accepted range '
                             'is an integer >= 0')
        if not (isinstance(self.drop_after, int) and self.drop_after >= 0):
            raise ValueError(f'drop_after={self.drop_after!r} is invalid: accepted range '
                             'is an integer >= 0 (0 = never)')
        if self.fallback not in FALLBACKS:
            raise ValueError(f'fallback={self.fallback!r} is invalid: accepted are '
                             + ', '.join(FALLBACKS))


@dataclass
class Counters:
    """Cumulative counts since step 0 (published in every WorldState)."""

    fallback: int = 0
    late: int = 0
    rejected_wrong_step: int = 0
    rejected_duplicate: int = 0
    rejected_non_finite: int = 0
    rejected_unknown_vehicle: int = 0
    frame_resends: int = 0
    startup_repeats: int = 0
    resend_answers: int = 0
    dropped: int = 0
    filter_changed: int = 0          # applied commands the CAV's safety filter changed
    unsafe_pairs: int = 0            # unsafe pairs the CAVs reported, applied commands
    rejoined: int = 0

    @property
    def rejected(self) -> int:
        """All rejected commands (late ones are counted apart)."""
        return (self.rejected_wrong_step + self.rejected_duplicate + self.rejected_non_finite
                + self.rejected_unknown_vehicle)

    def as_dict(self) -> dict[str, int]:
        d = {f.name: getattr(self, f.name) for f in fields(self)}
        d['rejected'] = self.rejected
        return d


_COUNTER_OF = {Verdict.LATE: 'late', Verdict.WRONG_STEP: 'rejected_wrong_step',
               Verdict.DUPLICATE: 'rejected_duplicate',
               Verdict.NON_FINITE: 'rejected_non_finite',
               Verdict.UNKNOWN_VEHICLE: 'rejected_unknown_vehicle'}


class LockStep:
    """Collects the commands of one step at a time for the vehicles on the road.

    Args:
        vehicle_ids: the ids the world simulates, in state order (on an open road, those
            on the road at step 0; :meth:`change_vehicles` changes them between steps).
        policy: the timeout policy.
        clock: monotonic time source in seconds (injectable for tests).
    """

    def __init__(self, vehicle_ids: Iterable[int], policy: Policy = Policy(),
                 clock: Callable[[], float] = time.monotonic) -> None:
        self.policy = policy
        self.clock = clock
        self.counters = Counters()
        self.owner: dict[int, str] = {}
        self.departed: set[int] = set()               # vehicles that left the road
        self.ids = np.zeros(0, dtype=np.int64)
        self.index: dict[int, int] = {}
        self.misses = np.zeros(0, dtype=np.int64)     # consecutive steps on the fallback
        self.dropped = np.zeros(0, dtype=bool)        # not waited for (rule 4)
        self.change_vehicles(vehicle_ids)
        self.received = 0
        self.awaited = 0                              # accepted commands of awaited ones
        self.expected = self.n                        # vehicles waited for this step
        self.dropped_now: list[int] = []              # dropped at the end of this step
        self.rejoined_now: list[int] = []             # re-admitted during this step
        self.step = 0
        self.resends = 0
        # step -> the ids that had answered it, for the steps whose frame was re-sent
        self.resent_answered: dict[int, set[int]] = {}
        self.started = self.clock()
        self.sent_at = self.started

    def change_vehicles(self, vehicle_ids: Iterable[int]) -> None:
        """The vehicles on the road from the next step on, in state order: on an open road
        some left and some entered since the last step. Called between steps (after
        :meth:`commands`, before :meth:`begin`). One that stays keeps its place in the
        barrier (its misses, whether it is dropped, its sender); one that entered is
        awaited from the next step on; one that left is never waited for again, its
        sender is released, and a command of it that comes after is late, not unknown.
        """
        ids = np.asarray(list(vehicle_ids), dtype=np.int64)
        index = {int(v): i for i, v in enumerate(ids)}
        if len(index) != ids.size:
            raise ValueError('vehicle_ids holds duplicate ids')
        before = np.array([self.index.get(v, -1) for v in index], dtype=np.int64)
        stays = before >= 0
        misses = np.zeros(ids.size, dtype=np.int64)
        dropped = np.zeros(ids.size, dtype=bool)
        misses[stays], dropped[stays] = self.misses[before[stays]], self.dropped[before[stays]]
        for v in self.index.keys() - index.keys():
            self.owner.pop(v, None)
            self.departed.add(v)
        self.departed -= index.keys()
        self.ids, self.index, self.misses, self.dropped = ids, index, misses, dropped
        n = ids.size
        self.ax = np.zeros(n)
        self.ay = np.zeros(n)
        self.changed = np.zeros(n, dtype=bool)     # what each CAV's filter did
        self.unsafe = np.zeros(n, dtype=np.int64)
        self.got = np.zeros(n, dtype=bool)

    @property
    def n(self) -> int:
        return int(self.ids.size)

    @property
    def complete(self) -> bool:
        """True when every awaited vehicle's command for the current step has been
        accepted (dropped vehicles are not awaited)."""
        return self.awaited == self.expected

    def missing_ids(self) -> list[int]:
        """Awaited ids whose command for the current step is still missing."""
        return [int(v) for v in self.ids[~self.got & ~self.dropped]]

    def begin(self, step: int) -> None:
        """Start collecting step ``step`` (its frame is being sent now)."""
        if self.resends and self.step > 0:
            self.resent_answered[self.step] = set(self.ids[self.got].tolist())
        self.step = int(step)
        self.got[:] = False
        self.received = 0
        self.awaited = 0
        self.expected = self.n - int(np.count_nonzero(self.dropped))
        self.dropped_now, self.rejoined_now = [], []
        self.resends = 0
        self.sent_at = self.clock()

    def sent(self) -> None:
        """The current frame has just been (re-)sent: restart the step timeout."""
        self.sent_at = self.clock()

    def offer(self, step: int, vehicle_id: int, ax: float, ay: float, sender: str = '',
              changed: bool = False, unsafe_pairs: int = 0) -> Verdict:
        """Offer one command (and what the CAV's safety filter did: ``changed``,
        ``unsafe_pairs``); returns its verdict (see the module docstring).

        Raises:
            DuplicateVehicleError: a second sender commands a known vehicle id.
        """
        i = self.index.get(int(vehicle_id))
        if i is None:
            if int(vehicle_id) in self.departed and step < self.step:
                return self._count(Verdict.LATE)     # sent before it left the road
            return self._count(Verdict.UNKNOWN_VEHICLE)
        first = self.owner.setdefault(int(vehicle_id), sender)
        if first != sender:
            raise DuplicateVehicleError(int(vehicle_id), first, sender)
        if step == 0 and self.step > 0 and math.isfinite(ax) and math.isfinite(ay):
            self.counters.startup_repeats += 1     # an answer to a startup repeat
            return Verdict.LATE
        if step < self.step:
            answered = self.resent_answered.get(int(step))
            if answered is not None and int(vehicle_id) in answered:
                self.counters.resend_answers += 1
                return Verdict.RESEND_ANSWER
            if self.dropped[i]:                    # rule 4: alive, behind the world
                self._readmit(i)
                self.expected += 1                 # awaited from the current step on
                self.misses[i] = 0
            return self._count(Verdict.LATE)
        if step > self.step:
            return self._count(Verdict.WRONG_STEP)
        if not (math.isfinite(ax) and math.isfinite(ay)):
            return self._count(Verdict.NON_FINITE)
        if self.got[i]:
            if step == 0:
                self.counters.startup_repeats += 1
                return Verdict.DUPLICATE
            if self.resends:
                self.counters.resend_answers += 1
                return Verdict.RESEND_ANSWER
            return self._count(Verdict.DUPLICATE)
        self.got[i] = True
        self.received += 1
        if self.dropped[i]:                        # rule 4: back in the barrier
            self._readmit(i)
        else:
            self.awaited += 1
        self.ax[i] = ax
        self.ay[i] = ay
        self.changed[i] = changed
        self.unsafe[i] = unsafe_pairs
        return Verdict.ACCEPTED

    def _readmit(self, i: int) -> None:
        """Rule 4: vehicle i (state order) is back in the barrier."""
        self.dropped[i] = False
        self.counters.rejoined += 1
        self.rejoined_now.append(int(self.ids[i]))

    def _count(self, verdict: Verdict) -> Verdict:
        name = _COUNTER_OF[verdict]
        setattr(self.counters, name, getattr(self.counters, name) + 1)
        return verdict

    def poll(self) -> Action:
        """The timeout policy: what to do now while the current step is incomplete.

        RESEND and FALLBACK are acted upon by the caller (re-send the frame, or call
        :meth:`commands` with fallback values). During startup (step 0) the answer is
        RESEND every ``startup_repeat_s`` (not counted) and FAIL after
        ``startup_timeout_s``.
        """
        if self.complete:
            return Action.WAIT
        now = self.clock()
        p = self.policy
        if self.step == 0:
            if now - self.started >= p.startup_timeout_s:
                return Action.FAIL
            if now - self.sent_at >= p.startup_repeat_s:
                self.sent_at = now
                return Action.RESEND
            return Action.WAIT
        if now - self.sent_at < p.step_timeout_s:
            return Action.WAIT
        if self.resends < p.max_resends:
            self.resends += 1
            self.counters.frame_resends += 1
            self.sent_at = now
            return Action.RESEND
        return Action.FALLBACK

    def commands(self, fallback_ax: np.ndarray | None = None,
                 fallback_ay: np.ndarray | None = None,
                 replaced: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray,
                                                              np.ndarray]:
        """(ax, ay, fell_back) of the current step, in state order.

        Vehicles without an accepted command get the fallback values (arrays over all
        vehicles; only the missing entries are used) and are counted in ``fallback``; the
        filter counts of the accepted ones go into ``filter_changed`` and
        ``unsafe_pairs``, except that a command the world replaces whatever it is
        (``replaced``, (n,) bool: a broken-down vehicle's) counts in ``unsafe_pairs`` only,
        as the batch engine counts them (tf_core.sim.incidents.override).
        Rule 4: those that now fell back ``drop_after`` steps in a row are dropped (their
        ids in ``dropped_now``, their sender released).
        """
        ax, ay = self.ax.copy(), self.ay.copy()
        fell_back = ~self.got
        applied = self.got if replaced is None else self.got & ~replaced
        self.counters.filter_changed += int(np.count_nonzero(self.changed & applied))
        self.counters.unsafe_pairs += int(self.unsafe[self.got].sum())
        k = int(np.count_nonzero(fell_back))
        if k:
            if fallback_ax is None or fallback_ay is None:
                raise ValueError(f'{k} command(s) missing and no fallback given')
            ax[fell_back] = fallback_ax[fell_back]
            ay[fell_back] = fallback_ay[fell_back]
            self.counters.fallback += k
            self.misses[fell_back] += 1
            self.misses[~fell_back] = 0
            if self.policy.drop_after:
                new = fell_back & ~self.dropped & (self.misses >= self.policy.drop_after)
                if new.any():
                    self.dropped |= new
                    self.dropped_now = [int(v) for v in self.ids[new]]
                    self.counters.dropped += len(self.dropped_now)
                    for v in self.dropped_now:
                        self.owner.pop(v, None)
        elif self.misses.any():
            self.misses[:] = 0
        return ax, ay, fell_back


def fallback_command(fallback: str, vx: np.ndarray, vy: np.ndarray, time_step: float,
                     ux_min: float, uy_max: float) -> tuple[np.ndarray, np.ndarray]:
    """The fallback accelerations of every vehicle (m/s^2).

    'brake': the backup policy of docs/safety.md, the command of a broken-down vehicle
    (tf_core.sim.incidents): ax = max(ux_min, -vx/T) (the strongest admissible
    deceleration, never reversing), ay = clip(-vy/T, -uy_max, uy_max) (stop drifting
    sideways); a vehicle on it stops and stays, an obstacle the others drive around.
    'coast': zero.
    """
    if fallback == 'coast':
        return np.zeros_like(vx), np.zeros_like(vy)
    if fallback == 'brake':
        return (backup_longitudinal(vx, -ux_min, time_step),
                backup_lateral(vy, uy_max, time_step))
    raise ValueError(f'fallback={fallback!r} is invalid: accepted are ' + ', '.join(FALLBACKS))
