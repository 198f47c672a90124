"""Mixed traffic on the ring (docs/mixed_traffic.md): the humans' place on their lanes,
and the strategy of a run with human drivers and trucks.

Who is human and which are trucks are drawn from the run's seed on streams of their own
(:mod:`tf_core.sim.kinds`); with the defaults a run is bit for bit the all-CAV run. Each
step the CAVs compute their commands by the compiled kernel (:mod:`tf_core.model.kernel`:
the humans do not nudge, its safety filter takes them at their reasonable worst case, and
a truck brakes and accelerates within its own limits), the humans theirs by
:func:`tf_core.model.human.commands` from the frame of their reaction time ago.
"""

from __future__ import annotations

from collections import deque

import numpy as np

from ..model import human
from ..model.kernel import EMERGENCY, HUMAN, accelerations_fn
from ..params import ParameterError, Scenario
from ..road.neighbours import RingOrder
from ..safety.blame import CrashCauses, Limits
from ..safety.monitor import overlapping_pairs
from ..state import Commands, VehicleState
from .kinds import STREAM, kinds, limits, trucks


def with_emergency(state: VehicleState, kind: np.ndarray, scenario: Scenario) -> VehicleState:
    """The state with the emergency vehicles' desired speed ``Traffic.emergency_speed``."""
    vd = np.where(kind == EMERGENCY, scenario.traffic.emergency_speed, state.desired_speed)
    return state.replace(desired_speed=vd)


class Travel:
    """Observer: over the flow window (the last ``window`` of ``steps`` steps), the mean
    speed (m/s) of the emergency vehicles and of the other CAV cars (not trucks), whose
    travel times per km (1000 / speed, s) the mixed-traffic study compares."""

    def __init__(self, kind: np.ndarray, truck: np.ndarray, steps: int, window: int) -> None:
        self.emergency = kind == EMERGENCY
        self.others = (kind != EMERGENCY) & (kind != HUMAN) & ~truck
        self.first = steps - window + 1
        self.sums = [0.0, 0.0]
        self.count = 0

    def on_step(self, k: int, old: VehicleState, commands: Commands, new: VehicleState,
                ring: RingOrder) -> None:
        if k < self.first:
            return
        self.count += 1
        for m, mask in enumerate((self.emergency, self.others)):
            if mask.any():
                self.sums[m] += float(new.vx[mask].mean())

    @property
    def speeds(self) -> tuple[float, float]:
        """(the emergency vehicles' mean speed, the other CAV cars'), m/s (0: none)."""
        return (self.sums[0] / max(self.count, 1), self.sums[1] / max(self.count, 1))


def nearest_lanes(y: np.ndarray, lane_width: float, lanes: int) -> np.ndarray:
    """(n,) the lane whose centre is nearest to each y (m)."""
    return np.clip(np.floor(y / lane_width), 0, lanes - 1).astype(np.int64)


def on_lanes(state: VehicleState, mask: np.ndarray, scenario: Scenario) -> VehicleState:
    """The state with the humans (``mask``) moved sideways onto their nearest lane's
    centre; ParameterError where that makes two vehicles overlap (zones of 4.G narrower
    than the lanes)."""
    t = scenario.traffic
    lanes = human.lane_count(scenario.road.width, t.lane_width)
    y = state.y.copy()
    y[mask] = t.lane_width * (nearest_lanes(y[mask], t.lane_width, lanes) + 0.5)
    out = state.replace(y=y)
    if overlapping_pairs(out, scenario.road.length):
        raise ParameterError(f'n={state.n} is invalid with traffic.cav_share='
                             f'{t.cav_share}: the humans on their lanes would overlap '
                             'vehicles of the narrower zones this many vehicles need',
                             name='n')
    return out


def start(state: VehicleState, scenario: Scenario, n: int, seed: int
          ) -> tuple[VehicleState, np.ndarray, np.ndarray]:
    """The first state of a mixed run from the placement's (``state``, of n vehicles from
    ``seed``), with each vehicle's kind and the trucks: the humans on their lanes'
    centres, the emergency vehicles at their desired speed (:func:`on_lanes`,
    :func:`with_emergency`). The batch engine and the ROS 2 world start from it.

    Returns (state, kind (n,) uint8, truck (n,) bool)."""
    kind = kinds(scenario, n, seed)
    truck, _ = trucks(scenario, n, seed)
    state = with_emergency(on_lanes(state, kind == HUMAN, scenario), kind, scenario)
    return state, kind, truck


def crash_causes(state: VehicleState, kind: np.ndarray, truck: np.ndarray,
                 scenario: Scenario) -> CrashCauses:
    """The observer of who caused each crash of a mixed run from its first ``state``
    (:mod:`tf_core.safety.blame`), with the humans' worst case of the filter and each
    vehicle's own limits."""
    st = scenario.strategy
    return CrashCauses(state, np.asarray(kind) == HUMAN, scenario.road.length,
                       Limits(-st.ux_min, st.filter_human_reaction, st.ux_max,
                              scenario.measurement.time_step, limits(scenario, truck)))


class HumanDrivers:
    """The human drivers of a mixed run: ``drive(state, ring, fx, fy)`` writes their
    commands (m/s^2) into fx and fy, called once per step in order from k = 0 (they keep
    their reaction time's frames, their lanes and their estimation errors).

    Args:
        scenario: a ring with mixed traffic (``Traffic.mixed``).
        kind: (n,) each vehicle's kind (:func:`tf_core.sim.kinds.kinds`).
        truck: (n,) bool, the trucks (:func:`tf_core.sim.kinds.trucks`).
        seed: the run's seed (the errors' stream).
    """

    def __init__(self, scenario: Scenario, kind: np.ndarray, truck: np.ndarray,
                 seed: int) -> None:
        s, t = scenario, scenario.traffic
        self.time_step = s.measurement.time_step
        self.humans = np.flatnonzero(np.asarray(kind) == HUMAN)
        self.p = human.coefficients(t)
        self.lanes = human.lane_count(s.road.width, t.lane_width)
        self.delay = int(round(t.reaction_time / self.time_step))
        self.frames: deque = deque(maxlen=self.delay + 1)
        self.lane: np.ndarray | None = None
        self.rng = np.random.default_rng([int(seed), STREAM, 1])
        n = truck.size
        self.err_s = self.rng.standard_normal(n)            # stationary: unit variance
        self.err_r = self.rng.standard_normal(n)
        self.error_time = t.error_time
        st = s.strategy
        self.limits = limits(s, truck)
        self.lateral = (st.uy_max, st.beta)
        self.reach = st.interaction_range
        self.road = s.road

    def drive(self, state: VehicleState, ring: RingOrder, fx: np.ndarray,
              fy: np.ndarray) -> None:
        """The humans' commands of this step into fx, fy ((n,), at their positions)."""
        if self.lane is None:
            self.lane = nearest_lanes(state.y, self.p[human.LANE_W], self.lanes)
        seen = human.frame(state.x, state.y, state.vx, state.vy, state.length, state.width,
                           ring.order)
        self.frames.append((seen, ring.rank.astype(np.int64),
                            state.desired_speed[ring.order]))
        old, rank, vds = self.frames[0]                       # the reaction time ago
        uy_max, beta = self.lateral
        human.commands(old, rank, vds, state.y, state.vx, state.vy, state.desired_speed,
                       self.humans, self.lane, self.err_s, self.err_r, self.p,
                       self.road.ring_length, self.road.width, self.reach, self.limits,
                       uy_max, beta, self.time_step, fx, fy)
        human.advance_errors(self.err_s, self.err_r, self.rng, self.time_step,
                             self.error_time)


def cav_limits(scenario: Scenario, truck: np.ndarray) -> np.ndarray | None:
    """The ``limits`` the CAVs' kernel takes: each vehicle's (:func:`limits`) where there are
    trucks, else None (the strategy's, the all-car kernel's path)."""
    return limits(scenario, truck) if truck.any() else None


class MixedStrategy:
    """The strategy of every vehicle of a mixed run: ``evaluate(state, ring=ring)``, called
    once per step in order from k = 0: the CAVs by the compiled kernel, the humans by
    :class:`HumanDrivers` (whose arguments it takes)."""

    def __init__(self, scenario: Scenario, kind: np.ndarray, truck: np.ndarray,
                 seed: int) -> None:
        self.kind = np.asarray(kind, dtype=np.uint8)
        self.cavs = np.flatnonzero(self.kind != HUMAN)
        self.kernel = accelerations_fn(scenario.strategy, scenario.road,
                                       scenario.measurement.time_step)
        self.kernel_limits = cav_limits(scenario, truck)
        self.humans = HumanDrivers(scenario, kind, truck, seed)

    def __call__(self, state: VehicleState, ego: np.ndarray | None = None,
                 ring: RingOrder | None = None) -> Commands:
        ring = RingOrder.of(state.x) if ring is None else ring
        n = state.n
        fx, fy = np.zeros(n), np.zeros(n)
        changed = np.zeros(n, dtype=bool)
        unsafe = np.zeros(n, dtype=np.int64)
        if self.cavs.size:
            cmd = self.kernel(state, ego=self.cavs, ring=ring, kind=self.kind,
                              limits=self.kernel_limits)
            fx[self.cavs], fy[self.cavs] = cmd.fx, cmd.fy
            changed[self.cavs], unsafe[self.cavs] = cmd.changed, cmd.unsafe_pairs
        self.humans.drive(state, ring, fx, fy)
        return Commands(fx=fx, fy=fy, changed=changed, unsafe_pairs=unsafe)
