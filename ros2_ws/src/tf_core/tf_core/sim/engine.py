"""The simulation core and the in-process batch engine.

In the style of JAX-MD's ``init_fn`` / ``apply_fn``, a run is made of pure pieces:

* :func:`init` ``(scenario, n, seed) -> state``: the initial placement of 4.G;
* the strategy, ``evaluate(state, ego=None, ring=None) -> Commands``: the compiled kernel
  (:func:`tf_core.model.kernel.accelerations_fn`) that the CAV nodes call too;
* :func:`step` ``(state, commands, scenario) -> state``: the kinematics of 4.G;
* observers that consume steps, ``on_step(k, old, commands, new, ring)``: the exact
  :class:`tf_core.safety.monitor.SafetyMonitor`, the :class:`tf_core.sim.detector.FlowWindow` and a
  :class:`Recorder`.

:func:`run` is the one step loop over them; the world node, which cannot loop (it waits
for the CAVs' commands), calls :func:`step` and :func:`observe` the same way. The ring
order of each new state is built once (:class:`tf_core.road.neighbours.RingOrder`) and serves
the observers of that step and the strategy's next evaluation.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field
from typing import Callable, Iterable, Protocol

import numpy as np

from ..model.kernel import HUMAN, accelerations_fn
from ..params import Scenario
from ..radio.aged_filter import Receivers, blind_pairs
from ..radio.channel import Channel, Memory, horizon
from ..road.neighbours import RingOrder
from ..safety.monitor import SafetyMonitor
from ..state import Commands, VehicleState
from . import humans, incidents
from .detector import FlowWindow
from .kinematics import advance
from .placement import initial_state

init = initial_state

RECORDED = ('x', 'y', 'vx', 'vy', 'fx', 'fy')


@dataclass(frozen=True)
class RunResult:
    """One run's fundamental-diagram point and safety counts.

    With an imperfect radio, ``unsafe_pairs`` counts the pairs of the true state that are
    neither longitudinally nor laterally safe (the invariant of docs/safety.md, checked on
    the world's state, which no vehicle sees), ``fallbacks`` the (vehicle, neighbour,
    step) cases where the aged filter could show neither and froze, and ``blind_pairs``
    the (pair, step) cases of a pair not longitudinally safe while one of the two held no
    valid beacon of the other (assumption H failed: :func:`tf_core.radio.aged_filter.blind_pairs`).
    In mixed traffic (``Scenario.traffic``) ``humans`` is the number of human-driven
    vehicles and ``crashes_by_cav``, ``crashes_by_human`` split the crashes by the kind of
    the vehicle that caused each (:mod:`tf_core.safety.blame`); ``emergency_speed_m_s`` and
    ``cav_speed_m_s`` are the mean speeds over the flow window of the emergency vehicles and
    of the other CAV cars (:class:`tf_core.sim.humans.Travel`).
    """

    scenario: str
    n: int
    seed: int
    steps: int
    density_veh_km: float
    flow_veh_h: float
    space_mean_flow_veh_h: float
    mean_speed_m_s: float
    detector_crossings: int
    crashes: int
    road_exits: int
    filter_changed_share: float
    unsafe_pairs: int
    wall_time_s: float
    safety: str
    fallbacks: int = 0
    blind_pairs: int = 0
    crashes_by_cav: int = 0
    crashes_by_human: int = 0
    humans: int = 0
    emergency_speed_m_s: float = 0.0
    cav_speed_m_s: float = 0.0
    trajectory: dict[str, np.ndarray] | None = field(default=None, repr=False)


class Observer(Protocol):
    """Consumes the steps of a run: the transition k-1 -> k (k = 1..K)."""

    def on_step(self, k: int, old: VehicleState, commands: Commands, new: VehicleState,
                ring: RingOrder) -> None:
        """old: the state at step k-1; commands: applied from it; new: the state at k;
        ring: the ring order of ``new``."""


def step(state: VehicleState, commands: Commands, scenario: Scenario) -> VehicleState:
    """The state one time step T later under the commands (Section 4.G kinematics)."""
    return advance(state, commands.fx, commands.fy, scenario.measurement.time_step,
                   scenario.road.length)


def observe(observers: Iterable[Observer], k: int, old: VehicleState, commands: Commands,
            new: VehicleState, previous: RingOrder | None = None) -> RingOrder:
    """Hand the transition into step k to every observer; returns the ring order of ``new``
    (built here once, for the observers and the next evaluation of the strategy; from
    ``previous``, the order of ``old``, when given)."""
    ring = RingOrder.of(new.x, previous)
    for obs in observers:
        obs.on_step(k, old, commands, new, ring)
    return ring


def applied(fx: np.ndarray, fy: np.ndarray) -> Commands:
    """Commands known only as accelerations (m/s^2, (n,)), as a world receives them from
    the CAVs: nothing of the safety filter's counts."""
    return Commands(fx=fx, fy=fy, changed=np.zeros(fx.size, dtype=bool),
                    unsafe_pairs=np.zeros(fx.size, dtype=np.int64))


def step_once(state: VehicleState, scenario: Scenario) -> tuple[VehicleState, Commands]:
    """One integration step of all vehicles: (next state, the commands applied)."""
    s = scenario
    cmd = accelerations_fn(s.strategy, s.road, s.measurement.time_step)(state)
    return step(state, cmd, s), cmd


class AgedStrategy:
    """The strategy of every vehicle on an imperfect radio: the channel, each receiver's
    memory, and the aged filter (:mod:`tf_core.radio.channel`, :mod:`tf_core.radio.aged_filter`).

    Called once per step, in order from k = 0, as ``evaluate(state, ring=ring)``: the
    beacons of step k go on the air, the delivery due at k is stored, and each vehicle
    computes its command from its own memory. The returned ``unsafe_pairs`` are those of
    the true state (the invariant's check, :class:`RunResult`), per vehicle.
    """

    def __init__(self, scenario: Scenario, n: int, seed: int) -> None:
        s = scenario
        radio, t = s.radio, s.measurement.time_step
        self.channel = Channel(radio, s.strategy, s.road, n, seed)
        self.memory = Memory(np.arange(n), n, radio, horizon(radio, s.strategy, s.road, t))
        l_long = max(length for length, _ in s.placement.classes)
        self.receivers = Receivers(s.strategy, s.road, radio, t, l_long)
        # local views hold what the strategy's aura and the filter read, not what passing
        # scans (its look-ahead over the road's width, its look back for followers): with
        # passing every receiver takes its whole view, as a CAV node does
        self.local_views = not s.strategy.passing
        # the filter's pair test on the true state; its count does not depend on the
        # strategy's terms, so none is evaluated (no repulsion, nudging or passing)
        check = dataclasses.replace(s.strategy, safety='filter', n_rp=0, n_ng=0,
                                    passing=False)
        self.check = accelerations_fn(check, s.road, t)
        self.k = 0
        self.fallbacks = 0
        self.blind_pairs = 0
        self._limits = (-s.strategy.ux_min, s.strategy.ux_max, t)

    def __call__(self, state: VehicleState, ego: np.ndarray | None = None,
                 ring: RingOrder | None = None) -> Commands:
        k = self.k
        ring = ring if ring is not None else RingOrder.of(state.x)
        delivery = self.channel.transmit(k, state)
        if delivery is not None:
            self.memory.receive(delivery, delivery.mask)
        self.memory.record_own(k, state.x)
        own = {'x': state.x, 'y': state.y, 'vx': state.vx, 'vy': state.vy}
        fx, fy, changed, fallbacks = self.receivers.commands(
            self.memory, k, own, state.length, state.width, state.desired_speed,
            state.vehicle_id, index=(state.x, ring) if self.local_views else None)
        self.fallbacks += int(fallbacks.sum())
        m = self.memory
        self.blind_pairs += blind_pairs(state.x, state.vx, state.length, m.sent, m.frames, k,
                                        m.latency, m.anchor(k), self.channel.range_m,
                                        ring.order, ring.rank, self.channel.road_length,
                                        *self._limits)
        self.k += 1
        return Commands(fx=fx, fy=fy, changed=changed,
                        unsafe_pairs=self.check(state, ring=ring).unsafe_pairs)


class Recorder:
    """Observer: per-step arrays of a run, (K + 1, n) each; row k is the state at step k
    and the accelerations applied from it (NaN in the last row)."""

    def __init__(self, first: VehicleState, steps: int) -> None:
        self.arrays = {name: np.full((steps + 1, first.n), np.nan) for name in RECORDED}
        self._put(0, first)

    def _put(self, k: int, state: VehicleState) -> None:
        for name in ('x', 'y', 'vx', 'vy'):
            self.arrays[name][k] = getattr(state, name)

    def on_step(self, k: int, old: VehicleState, commands: Commands, new: VehicleState,
                ring: RingOrder) -> None:
        self.arrays['fx'][k - 1], self.arrays['fy'][k - 1] = commands.fx, commands.fy
        self._put(k, new)


class _Counts:
    """Observer: the safety filter's changed commands and unsafe pairs over a run."""

    changed = 0
    unsafe_pairs = 0

    def on_step(self, k: int, old: VehicleState, commands: Commands, new: VehicleState,
                ring: RingOrder) -> None:
        self.changed += int(np.count_nonzero(commands.changed))
        self.unsafe_pairs += int(commands.unsafe_pairs.sum())


def run(scenario: Scenario, n: int, seed: int, steps: int | None = None,
        record: bool = False, progress: Callable[[int, int], None] | None = None,
        evaluate: Callable[..., Commands] | None = None) -> RunResult:
    """Simulate ``steps`` steps (default: the scenario's K) of n vehicles from ``seed``.

    Args:
        scenario: the scenario.
        n: number of vehicles.
        seed: the seed of the initial state.
        steps: number of steps, overriding the scenario's K (the window shrinks to fit).
        record: keep every step's x, y, vx, vy, fx, fy (arrays (steps + 1, n)).
        progress: called as progress(step, steps) every 100 steps.
        evaluate: the strategy, ``evaluate(state, ego=None, ring=None) -> Commands``;
            None: the compiled kernel (the tests pass the numpy reference here), or on an
            imperfect radio (``scenario.radio``) the vehicles' :class:`AgedStrategy`.
    """
    meas = scenario.measurement
    k_steps = meas.steps if steps is None else int(steps)
    if k_steps <= 0:
        raise ValueError(f'steps={k_steps} is invalid: accepted range is an integer > 0')
    road = scenario.road
    start = time.perf_counter()
    incidents.check(scenario, n)
    state = init(scenario, n, seed)
    mixed = scenario.traffic.mixed
    if mixed:
        state, kind, truck = humans.start(state, scenario, n, seed)
        human = kind == HUMAN
    if evaluate is None:
        evaluate = (humans.MixedStrategy(scenario, kind, truck, seed) if mixed
                    else accelerations_fn(scenario.strategy, road, meas.time_step)
                    if scenario.radio.perfect(scenario.strategy)
                    else AgedStrategy(scenario, state.n, seed))
    stops = incidents.any_stopped(scenario)
    flow = FlowWindow(steps=k_steps, window=min(meas.window, k_steps),
                      time_step=meas.time_step, road_length=road.length,
                      detector_x=scenario.detector_x, n=n)
    monitor = SafetyMonitor(road.length, road.width)
    ring = RingOrder.of(state.x)
    monitor.observe(state, ring)
    counts = _Counts()
    recorder = Recorder(state, k_steps) if record else None
    causes = humans.crash_causes(state, kind, truck, scenario) if mixed else None
    travel = (humans.Travel(kind, truck, k_steps, min(meas.window, k_steps)) if mixed
              else None)
    observers = [flow, monitor, counts] + [o for o in (recorder, causes, travel)
                                           if o is not None]
    for k in range(1, k_steps + 1):
        cmd = evaluate(state, ring=ring)
        if stops:
            cmd = incidents.override(
                cmd, state, incidents.stopped(scenario, n, state.vehicle_id, k - 1), scenario)
        new = step(state, cmd, scenario)
        ring = observe(observers, k, state, cmd, new, ring)
        state = new
        if progress is not None and k % 100 == 0:
            progress(k, k_steps)
    return RunResult(
        scenario=scenario.name, n=n, seed=seed, steps=k_steps,
        density_veh_km=flow.density_veh_km, flow_veh_h=flow.flow_veh_h,
        space_mean_flow_veh_h=flow.space_mean_flow_veh_h,
        mean_speed_m_s=flow.mean_speed_m_s, detector_crossings=flow.crossings,
        crashes=monitor.crashes, road_exits=monitor.road_exits,
        filter_changed_share=counts.changed / (n * k_steps),
        unsafe_pairs=counts.unsafe_pairs, wall_time_s=time.perf_counter() - start,
        safety=scenario.strategy.safety,
        fallbacks=getattr(evaluate, 'fallbacks', 0),
        blind_pairs=getattr(evaluate, 'blind_pairs', 0),
        crashes_by_cav=causes.by_cav if causes else 0,
        crashes_by_human=causes.by_human if causes else 0,
        humans=int(human.sum()) if mixed else 0,
        emergency_speed_m_s=travel.speeds[0] if mixed else 0.0,
        cav_speed_m_s=travel.speeds[1] if mixed else 0.0,
        trajectory=None if recorder is None else recorder.arrays)


def main() -> int:
    """Compile the core's numba functions into their disk cache (or load them from it).

    ``scripts/setup.sh`` runs this, so that the first run after a fresh install does not
    compile, nor do many CAV nodes that start at once.
    """
    from ..params import load_scenario
    start = time.perf_counter()
    run(load_scenario('nominal_nudging'), 20, seed=1, steps=2)
    run(load_scenario('nominal_nudging', radio={'loss': 0.5, 'latency': 1}), 20, seed=1,
        steps=2)                                    # the radio's kernels too
    print(f'[setup] compiled kernels ready ({time.perf_counter() - start:.1f} s)')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
