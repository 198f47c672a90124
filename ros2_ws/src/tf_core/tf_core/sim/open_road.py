"""The batch engine of an open road (docs/roads.md): demand in, vehicles through, out.

The vehicles live on [0, L] of a ring ``Road.ring_length`` = 4 L long, the rest of which
stays empty: with Delta < L no two vehicles ever interact across the seam, so the ring's
whole machinery (its order, windows, the compiled strategy and filter, the kinematics)
serves unchanged, and the road's edges reach the kernel as its profile
(:func:`tf_core.model.kernel.road_kernel`). One step, from the state at k - 1:

1. the commands of every vehicle (the kernel: strategy, passing, safety filter);
2. the kinematics of 4.G; the measurement of the step (:mod:`tf_core.sim.road_measure`);
3. vehicles whose centre reached x = L leave;
4. each boundary's arrivals join its point queue, and its queue enters where the safety
   filter's invariant holds with the vehicle placed (:mod:`tf_core.sim.boundaries`);
5. the exact safety measurement of the new state (against the road's edges), and the
   conservation of vehicles: arrived = left + on the road + queued.

Every random draw is an arrival's, from the boundaries' generators seeded by the run's
seed: a (scenario, seed) pair always gives the same run.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Callable, Protocol

import numpy as np

from ..model.kernel import accelerations_fn
from ..params import ParameterError, Scenario
from ..road.neighbours import RingOrder
from ..road.profile import Profile
from ..safety.monitor import SafetyMonitor
from ..state import Commands, VehicleState
from .boundaries import Boundary, admit, boundaries
from .kinematics import advance
from .road_measure import RoadMeasure


def empty_state() -> VehicleState:
    """No vehicles: the road at t = 0."""
    f = np.empty(0)
    return VehicleState(vehicle_id=np.empty(0, dtype=np.int64), x=f, y=f, vx=f, vy=f,
                        length=f, width=f, desired_speed=f)


@dataclass
class Ledger:
    """Every vehicle that arrived, by id (ids are given in order of entry, from 0).

    Attributes (lists, one entry per entered vehicle): origin (boundary index), arrival
    and entry steps, and the exit step (-1 while on the road).
    """

    origin: list[int]
    arrival: list[int]
    entry: list[int]
    exit: list[int]

    @property
    def entered(self) -> int:
        return len(self.entry)


class RoadObserver(Protocol):
    """Consumes the steps of an open-road run: the state after step k (vehicles left and
    entered), its ring order, the boundaries and the ledger."""

    def on_road_step(self, k: int, state: VehicleState, ring: RingOrder,
                     bounds: list[Boundary], ledger: Ledger) -> None:
        ...


class RoadRecorder:
    """Observer: the states of an open road's run as arrays (K + 1, N) over the N vehicles
    that entered (column = vehicle id), NaN where a vehicle is not on the road; row k is
    the state after step k (row 0: the empty road).

    ``arrays()``: x, y, vx, vy (m, m/s) as such arrays.
    """

    NAMES = ('x', 'y', 'vx', 'vy')

    def __init__(self) -> None:
        self.rows: list[tuple[np.ndarray, ...]] = [(_NONE,) + (np.empty(0),) * 4]

    def on_road_step(self, k: int, state: VehicleState, ring: RingOrder,
                     bounds: list[Boundary], ledger: Ledger) -> None:
        self.rows.append((state.vehicle_id.copy(),)
                         + tuple(getattr(state, name).copy() for name in self.NAMES))

    def arrays(self) -> dict[str, np.ndarray]:
        n = max((int(row[0][-1]) + 1 for row in self.rows if row[0].size), default=0)
        out = {name: np.full((len(self.rows), n), np.nan) for name in self.NAMES}
        for k, (ids, *values) in enumerate(self.rows):
            for name, v in zip(self.NAMES, values):
                out[name][k, ids] = v
        return out


@dataclass(frozen=True)
class OpenRunResult:
    """One open-road run: its counts, its safety and the measurement.

    Attributes:
        scenario, seed, steps: the run; time_step: T, s.
        arrived, entered, queued: per boundary (upstream first, then the ramps).
        left, present: vehicles that left at x = L, and on the road at the end.
        crashes, road_exits: the exact measurement (overlap and road-exit onsets).
        unsafe_pairs: pairs the safety filter found neither L nor Y (0 from a safe start).
        filter_changed_share: share of the vehicle-steps whose command the filter changed.
        vehicle_steps: the sum over steps of the vehicles on the road.
        wall_time_s: wall-clock time of the run, s.
        measure: the detectors, cells and queues (:class:`RoadMeasure`).
        ledger: every vehicle's origin, arrival, entry and exit steps.
        boundary_names: the boundaries' names, in order.
    """

    scenario: str
    seed: int
    steps: int
    time_step: float
    arrived: tuple[int, ...]
    entered: tuple[int, ...]
    queued: tuple[int, ...]
    left: int
    present: int
    crashes: int
    road_exits: int
    unsafe_pairs: int
    filter_changed_share: float
    vehicle_steps: int
    wall_time_s: float
    measure: RoadMeasure
    ledger: Ledger
    boundary_names: tuple[str, ...]

    def counts_text(self) -> str:
        """The run's counts in one line (``python -m tf_core.run`` and the world node print
        it): arrivals, entries, exits, queues, safety, the filter, the vehicle-steps."""
        return (f'arrived {sum(self.arrived)}, entered {sum(self.entered)}, left {self.left}, '
                f'on the road {self.present}, queued {sum(self.queued)}; crashes '
                f'{self.crashes}, road exits {self.road_exits}, unsafe pairs '
                f'{self.unsafe_pairs}, filter changed {100 * self.filter_changed_share:.1f} % '
                f'of commands; {self.vehicle_steps} vehicle-steps')

    @property
    def flow_veh_h(self) -> float:
        """The flow at the most downstream detector over the run, veh/h (0 without
        detectors): the last line of ``python -m tf_core.run`` on an open road."""
        return self.measure.outflow_veh_h()


@dataclass(frozen=True)
class Change:
    """Who left and who entered in one step (vehicle ids, ascending, (m,) int64 each), where
    the step took those that left (``left_x``, m, >= L) and each entered vehicle's index
    among its boundary's arrivals (``arrival``, (m,))."""

    left: np.ndarray
    left_x: np.ndarray
    entered: np.ndarray
    arrival: np.ndarray


class OpenRoad:
    """An open road stepped one step at a time: the loop of :func:`run`, for a caller that
    gets the commands from elsewhere (the world node of the distributed runtime, whose
    CAVs each compute their own from the frame of the step).

    Args:
        scenario: an open road (``Road.kind`` open).
        seed: the seed of the arrivals (an integer >= 0).
        steps: number of steps (None: the scenario's K).

    Attributes: ``k`` (the steps done), ``state`` (the vehicles on the road after step k,
    in order of id), ``ring`` (its ring order), ``bounds``, ``measure``, ``monitor``,
    ``ledger``, ``left`` and the filter's counts.
    """

    def __init__(self, scenario: Scenario, seed: int, steps: int | None = None) -> None:
        s = scenario
        if s.road.kind != 'open':
            raise ParameterError(f'road.kind={s.road.kind!r} is invalid: accepted is open '
                                 '(the ring runs in tf_core.sim.engine)')
        if not isinstance(seed, (int, np.integer)) or seed < 0:
            raise ParameterError(f'seed={seed!r} is invalid: accepted range is an integer '
                                 '>= 0')
        self.steps = s.measurement.steps if steps is None else int(steps)
        if self.steps <= 0:
            raise ParameterError(f'steps={self.steps} is invalid: accepted range is an '
                                 'integer > 0')
        self.scenario, self.seed = s, int(seed)
        self.time_step = s.measurement.time_step
        self.profile = Profile.of(s.road)
        self.bounds = boundaries(s, int(seed), self.steps)
        self.measure = RoadMeasure(s, self.steps, len(self.bounds))
        self.monitor = SafetyMonitor(s.road.ring_length, s.road.width, self.profile)
        self.ledger = Ledger([], [], [], [])
        self.state = empty_state()
        self.ring = RingOrder.of(self.state.x)
        self.k = 0
        self.left = self.changed = self.unsafe = self.vehicle_steps = 0

    def step(self, cmd: Commands | None) -> Change:
        """Step k -> k + 1 with the commands ``cmd`` of the vehicles in ``state`` (None
        when the road is empty): the kinematics, the exits at x = L, the arrivals and
        entries, the measurement (steps 2-5 of the module docstring)."""
        s, road, t = self.scenario, self.scenario.road, self.time_step
        state, measure, ledger = self.state, self.measure, self.ledger
        k = self.k + 1
        gone, gone_x = _NONE, np.empty(0)
        if state.n:
            self.changed += int(np.count_nonzero(cmd.changed))
            self.unsafe += int(cmd.unsafe_pairs.sum())
            self.vehicle_steps += state.n
            moved = advance(state, cmd.fx, cmd.fy, t, road.ring_length)
            measure.on_move(k, state.x, moved.x)
            out = moved.x >= road.length
            if out.any():
                gone, gone_x = moved.vehicle_id[out], moved.x[out]
                for vid in gone:
                    ledger.exit[vid] = k
                self.left += int(gone.size)
                moved = moved.take(np.flatnonzero(~out))
        else:
            moved = state
        first_id = ledger.entered
        arrival: list[int] = []
        for index, b in enumerate(self.bounds):
            col = (k - 1) // measure.interval_steps
            measure.arrivals[index, col] += b.arrive(k)
            first = b.entered
            moved, count = admit(moved, b, s, self.profile, ledger.entered)
            measure.entries[index, col] += count
            arrival += range(first, first + count)
            if count:
                ledger.origin += [index] * count
                ledger.arrival += b.step[first:first + count].tolist()
                ledger.entry += [k] * count
                ledger.exit += [-1] * count
            measure.queue[k, index] = b.queued
        self.ring = RingOrder.of(moved.x, self.ring)
        self.monitor.observe(moved, self.ring)
        self.state, self.k = moved, k
        return Change(left=gone, left_x=gone_x,
                      entered=np.arange(first_id, ledger.entered, dtype=np.int64),
                      arrival=np.array(arrival, dtype=np.int64))

    def add_arrival(self, boundary: int, length: float, width: float,
                    desired_speed: float) -> tuple[int, int]:
        """One more vehicle at boundary ``boundary`` (index), arriving in the next step,
        after that step's drawn arrivals (a CAV started by hand; it draws nothing, so the
        demand's vehicles stay what they were). Returns (its index among the boundary's
        arrivals, how many wait before it)."""
        b = self.bounds[boundary]
        ahead = int(np.searchsorted(b.step, self.k + 1, side='right')) - b.entered
        i = b.add(self.k + 1, length, width, desired_speed, 0.5 * self.scenario.road.width)
        return i, ahead

    def result(self, wall_time_s: float = 0.0) -> OpenRunResult:
        """The run so far (its counts, safety and measurement)."""
        bounds, state = self.bounds, self.state
        return OpenRunResult(
            scenario=self.scenario.name, seed=self.seed, steps=self.steps,
            time_step=self.time_step, arrived=tuple(b.arrived for b in bounds),
            entered=tuple(b.entered for b in bounds), queued=tuple(b.queued for b in bounds),
            left=self.left, present=state.n, crashes=self.monitor.crashes,
            road_exits=self.monitor.road_exits, unsafe_pairs=self.unsafe,
            filter_changed_share=self.changed / max(self.vehicle_steps, 1),
            vehicle_steps=self.vehicle_steps, wall_time_s=wall_time_s, measure=self.measure,
            ledger=self.ledger, boundary_names=tuple(b.name for b in bounds))


_NONE = np.empty(0, dtype=np.int64)


def run(scenario: Scenario, seed: int, steps: int | None = None,
        evaluate: Callable[..., Commands] | None = None,
        observers: tuple[RoadObserver, ...] = (),
        progress: Callable[[int, int], None] | None = None) -> OpenRunResult:
    """Simulate an open road for ``steps`` steps (default: the scenario's K) from ``seed``.

    Args:
        scenario: an open road (``Road.kind`` open).
        seed: the seed of the arrivals (an integer >= 0).
        steps: number of steps, overriding the scenario's K.
        evaluate: the strategy, ``evaluate(state, ego=None, ring=None) -> Commands``;
            None: the compiled kernel (the tests pass the numpy reference here).
        observers: called after every step (:class:`RoadObserver`).
        progress: called as progress(step, steps) every 100 steps.
    """
    start = time.perf_counter()
    road = OpenRoad(scenario, seed, steps)
    if evaluate is None:
        evaluate = accelerations_fn(scenario.strategy, scenario.road, road.time_step)
    while road.k < road.steps:
        road.step(evaluate(road.state, ring=road.ring) if road.state.n else None)
        for obs in observers:
            obs.on_road_step(road.k, road.state, road.ring, road.bounds, road.ledger)
        if progress is not None and road.k % 100 == 0:
            progress(road.k, road.steps)
    return road.result(time.perf_counter() - start)
