"""What a CAV computes from a BeaconFrame: its own acceleration, and nothing else.

Pure Python + numpy (no ROS): a CAV node is a thin adapter around an evaluator.

- :class:`SoloEvaluator` (the ``vehicle`` executable): calls the compiled strategy
  (``tf_core.model.kernel.accelerations_fn``, the batch engine's) with ``ego=[own index]`` on the
  snapshot the frame carries, for its own vehicle only.
- :class:`SharedEvaluator` (``vehicle_host``, many CAV nodes in one process): the first
  node of the host to see frame k evaluates the accelerations of all of the host's vehicles
  in one vectorised call (``ego`` = their indices) and caches them; every node then
  publishes its own command from its own callback. The kernel gives bit-for-bit the same
  numbers for a vehicle whether it is computed alone or with others (tf_core's design;
  tested in tests/nodes/test_cav.py), so this changes speed, not results.

Both only ever read the frame: the snapshot of positions, speeds and sizes that the V2V
beacons carry. Neither has access to the world's arrays.

On an imperfect V2V radio (the scenario's ``radio``: loss, latency or a range below Delta)
the frame is no longer everyone's view. Each evaluator then keeps a memory of what the
radio delivered to its vehicles (:class:`AgedView`: one :class:`tf_core.radio.channel.Memory` for
the host's vehicles, or for the solo vehicle), fed once per step from the frame's
delivered beacons and reception mask, and computes the commands with the aged filter
(:class:`tf_core.radio.aged_filter.Receivers`); of the frame's x, y, vx, vy it reads only its own
vehicles' entries (their own sensors). This is the batch engine's
:class:`tf_core.sim.engine.AgedStrategy` receiver by receiver, bit for bit, as long as every
step's frame arrives, in order. A re-sent frame gets the cached commands (the memory is
updated once per step); a step that never arrived (the world fell back for the vehicles)
is a fault: the evaluator warns once and goes on with what it has.

Frames arrive serialized (the CAV nodes subscribe with ``raw=True``) and
:meth:`SoloEvaluator.decode` turns the bytes into a message with the decoder the node
injects (rclpy's ``deserialize_message``): a host's evaluator decodes each frame once, and
its other CAV nodes get the same decoded frame for byte-identical bytes. Deserialising a
450-vehicle BeaconFrame costs ~35 us; once per CAV node it was ~30 % of a host's CPU.
"""

from __future__ import annotations

from typing import Any, Callable, Iterable, NamedTuple

import numpy as np

from tf_core.model.kernel import HUMAN, accelerations_fn
from tf_core.params import Scenario
from tf_core.radio.aged_filter import Receivers
from tf_core.radio.channel import Delivery, Memory, horizon, unpack_rows
from tf_core.sim.humans import cav_limits
from tf_core.state import VehicleState

Warn = Callable[[str], None]


class Answer(NamedTuple):
    """A vehicle's answer to a frame: its command (ax, ay, m/s^2) and what its safety
    filter did (the batch engine's counts): ``changed``, the nominal command changed;
    ``unsafe_pairs``, the pairs of it found unsafe (0 on an imperfect radio, where the
    vehicle does not see the true state)."""

    ax: float
    ay: float
    changed: bool
    unsafe_pairs: int


class CavError(RuntimeError):
    """The frame cannot be answered (unknown own id, another road, malformed frame)."""


def frame_state(msg: Any) -> VehicleState:
    """The VehicleState a BeaconFrame carries (zero-copy views of its arrays).

    Raises CavError when the arrays disagree in length or the ids are not ascending.
    """
    f = np.float64
    ids = np.frombuffer(msg.vehicle_id, dtype=np.uint32).astype(np.int64)
    arrays = {name: np.frombuffer(getattr(msg, name), dtype=f)
              for name in ('x', 'y', 'vx', 'vy', 'length', 'width', 'desired_speed')}
    bad = [k for k, a in arrays.items() if a.shape != ids.shape]
    if bad:
        raise CavError(f'malformed BeaconFrame at step {msg.step}: {bad[0]} has '
                       f'{arrays[bad[0]].size} entries for {ids.size} vehicle ids')
    if ids.size > 1 and not np.all(ids[1:] > ids[:-1]):
        raise CavError(f'malformed BeaconFrame at step {msg.step}: vehicle_id not ascending')
    return VehicleState(vehicle_id=ids, **arrays)


def check_road(msg: Any, scenario: Scenario) -> None:
    """Raise CavError when the frame's road is not the scenario's (another configuration)."""
    road = scenario.road
    if msg.road_length != road.length or msg.road_width != road.width:
        raise CavError(f'the BeaconFrame\'s road ({msg.road_length:g} m x '
                       f'{msg.road_width:g} m) is not scenario {scenario.name!r}\'s '
                       f'({road.length:g} m x {road.width:g} m): world and vehicles run '
                       'different scenarios')


def positions(ids_in_frame: np.ndarray, wanted: np.ndarray, step: int) -> np.ndarray:
    """Positions of ``wanted`` ids in the (ascending) frame ids; CavError for unknown ones."""
    pos = np.searchsorted(ids_in_frame, wanted)
    pos_c = np.minimum(pos, max(ids_in_frame.size - 1, 0))
    found = (pos < ids_in_frame.size) & (ids_in_frame[pos_c] == wanted)
    if not np.all(found):
        missing = [int(v) for v in wanted[~found]]
        n = ids_in_frame.size
        span = f'ids {ids_in_frame[0]}..{ids_in_frame[-1]}' if n else 'no vehicles'
        raise CavError(f'vehicle_id={missing[0]} is not in the world\'s BeaconFrame of step '
                       f'{step} ({n} vehicles, {span}): accepted are the ids the world '
                       'simulates' + (f' (also unknown: {missing[1:6]})'
                                      if len(missing) > 1 else ''))
    return pos


def check_radio(msg: Any, scenario: Scenario) -> None:
    """Raise CavError when the frame's radio (beacons delivered or not) cannot be the
    scenario's: a world on an imperfect radio delivers beacons at every step 0 (the join)
    and a world on a perfect one never does."""
    perfect = scenario.radio.perfect(scenario.strategy)
    if perfect and len(msg.beacon_x):
        raise CavError(f'the BeaconFrame of step {msg.step} delivers beacons (the world runs '
                       'an imperfect V2V radio) but this vehicle\'s radio is perfect: world '
                       'and vehicles must agree on the v2v_* parameters')
    if not perfect and msg.step == 0 and not len(msg.beacon_x):
        raise CavError('the BeaconFrame of step 0 delivers no beacons (the world runs a '
                       'perfect V2V radio) but this vehicle\'s radio is imperfect: world and '
                       'vehicles must agree on the v2v_* parameters')


def frame_kinds(msg: Any, scenario: Scenario, rows: np.ndarray
                ) -> tuple[np.ndarray | None, np.ndarray | None]:
    """(kind, limits) of the frame for the kernel (tf_core.sim.humans.MixedStrategy's): each
    vehicle's kind and, where there are trucks, each one's limits; (None, None) when every
    vehicle is a CAV car. Raises CavError when the frame's mixed traffic is not the
    scenario's, or a vehicle at ``rows`` is a human driver (the world drives those)."""
    # writable copies: the kernel then sees the batch engine's types (as _store's)
    kind = np.array(np.frombuffer(msg.kind, dtype=np.uint8))
    mixed = scenario.traffic.mixed
    if not mixed:
        if kind.size:
            raise CavError(f'the BeaconFrame of step {msg.step} has mixed traffic (kind) but '
                           'this vehicle\'s has none: world and vehicles must agree on '
                           'cav_share, truck_share and emergency')
        return None, None
    truck = np.frombuffer(msg.truck, dtype=np.uint8)
    if kind.size != len(msg.vehicle_id) or truck.size != kind.size:
        raise CavError(f'the BeaconFrame of step {msg.step} has no mixed traffic (kind, '
                       'truck) for its vehicles but this vehicle\'s has: world and vehicles '
                       'must agree on cav_share, truck_share and emergency')
    drivers = kind[rows] == HUMAN
    if drivers.any():
        ids = np.frombuffer(msg.vehicle_id, dtype=np.uint32)[rows[drivers]]
        raise CavError(f'vehicle_id={int(ids[0])} is a human driver in the world\'s '
                       'BeaconFrame (kind 0): the world drives it; start CAV nodes for the '
                       'CAVs only (vehicle_host skips the humans)')
    return kind, cav_limits(scenario, truck.astype(bool))


class AgedView:
    """The commands of E vehicles on an imperfect radio, each from its own memory.

    Args:
        scenario: the scenario (strategy, road, radio, time step, vehicle classes).
        vehicle_ids: the E vehicles (ascending).
        warn: where a fault (a missed step, a stale or unexpected frame) is reported.

    :meth:`commands` is called with every frame, re-sent ones included; the memory is
    updated once per new step, and the commands of a step are cached.
    """

    def __init__(self, scenario: Scenario, vehicle_ids: np.ndarray,
                 warn: Warn | None = None) -> None:
        s = scenario
        self.scenario, self.radio = s, s.radio
        self.ids = np.asarray(vehicle_ids, dtype=np.int64)
        l_long = max(length for length, _ in s.placement.classes)
        self.receivers = Receivers(s.strategy, s.road, s.radio, s.measurement.time_step,
                                   l_long)
        self.reach = s.radio.reach(s.strategy)
        self.warn = warn or (lambda text: None)
        self.memory: Memory | None = None
        self.rows = np.zeros(0, dtype=np.int64)  # the vehicles' positions in the frame
        self.frame_ids = b''
        self.step = -1               # the last step stored in the memory
        self.own_x = np.zeros(0)     # the vehicles' x at that step, m
        self.cache: dict[tuple[int, bytes], tuple[np.ndarray, np.ndarray, np.ndarray]] = {}
        self.latest: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
        self.updates = 0
        self.missed = 0              # steps that never arrived
        self.stale = 0               # frames of an earlier step than the memory's
        self._warned: set[str] = set()

    def _warn_once(self, kind: str, text: str) -> None:
        if kind not in self._warned:
            self._warned.add(kind)
            self.warn(text + ' (warned once)')

    def commands(self, msg: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(ax, ay, changed), (E,): the accelerations (m/s^2) of the vehicles answering
        frame ``msg``, and whether the aged filter changed each nominal command."""
        key = (int(msg.step), msg.x.tobytes())
        got = self.cache.get(key)
        if got is not None:
            return got
        check_road(msg, self.scenario)
        check_radio(msg, self.scenario)
        state = frame_state(msg)
        k = key[0]
        ids = msg.vehicle_id.tobytes()
        if self.memory is not None and ids != self.frame_ids:
            self._warn_once('ids', f'step {k}: the frame\'s vehicles changed: the radio '
                            'memory starts again')
            self.memory = None
        elif self.memory is not None and k <= self.step:
            if k > 0:
                # a frame of an earlier step, after a later one (answered late: not applied)
                self.stale += 1
                self._warn_once('stale', f'step {k}: a frame of an earlier step than the '
                                f'last one ({self.step}): answered with the commands of '
                                f'step {self.step}, the memory unchanged')
                return self.latest
            self._warn_once('restart', f'step 0 again after step {self.step}: a new run, '
                            'the radio memory starts again')
            self.memory = None
        if self.memory is None:
            self._start(state, k, ids)
        elif k > self.step + 1:
            self._missed(k)
        self._store(msg, state, k)
        result = self._evaluate(state, k)
        if k == 0:
            self.cache = {key: result}   # step 0 stays cached (startup repeats)
        else:
            self.cache = {c: r for c, r in self.cache.items() if c[0] in (0, self.step - 1)}
            self.cache[key] = result
        self.latest = result
        return result

    def _start(self, state: VehicleState, k: int, ids: bytes) -> None:
        """A fresh memory for the frame's vehicles (the join of step 0, or a late one)."""
        self.rows = positions(state.vehicle_id, self.ids, k)
        s = self.scenario
        self.memory = Memory(self.rows, state.n, self.radio,
                             horizon(self.radio, s.strategy, s.road, s.measurement.time_step))
        self.frame_ids, self.cache, self.latest = ids, {}, None
        if k > 0:
            # joined late: nothing heard, nowhere recorded; the range rule then assumes it
            # travelled the whole range since the hold window began (a stopped vehicle may
            # be right ahead) until its own positions fill the window
            self.missed += k
            self._warn_once('late', f'joined the run at step {k} on an imperfect radio: no '
                            'memory of the steps before (not the batch run any more)')
            x0 = np.mod(state.x[self.rows] - self.reach, self.scenario.road.length)
            for s in range(self.memory.anchor(k), k):
                self.memory.record_own(s, x0)

    def _missed(self, k: int) -> None:
        """Steps step + 1 .. k - 1 never arrived: their own positions are taken as the last
        known ones (x never decreases: the range rule stays on the safe side)."""
        gap = k - self.step - 1
        self.missed += gap
        self._warn_once('gap', f'step {k}: {gap} step(s) after step {self.step} never '
                        'arrived: going on with the radio memory as it is (a fault: not the '
                        'batch run any more)')
        for s in range(max(self.step + 1, self.memory.anchor(k)), k):
            self.memory.record_own(s, self.own_x)

    def _store(self, msg: Any, state: VehicleState, k: int) -> None:
        """The beacons the frame delivers to the vehicles, and their own positions."""
        n = state.n
        if len(msg.beacon_x):
            # writable copies: the compiled functions then see the batch engine's types (a
            # read-only view would be compiled once more)
            beacons = {name: np.array(getattr(msg, f'beacon_{name}'), dtype=np.float64)
                       for name in ('x', 'y', 'vx', 'vy')}
            bad = [name for name, a in beacons.items() if a.size != n]
            if bad:
                raise CavError(f'malformed BeaconFrame at step {k}: beacon_{bad[0]} has '
                               f'{beacons[bad[0]].size} entries for {n} vehicles')
            try:
                mask = unpack_rows(np.frombuffer(msg.delivered, dtype=np.uint8), n,
                                   self.rows)
            except ValueError as err:
                raise CavError(f'malformed BeaconFrame at step {k}: {err}') from None
            if msg.beacon_step > k:
                raise CavError(f'malformed BeaconFrame at step {k}: beacons sent at step '
                               f'{msg.beacon_step}, later than the frame')
            self.memory.receive(Delivery(sent=int(msg.beacon_step), mask=mask, **beacons),
                                mask)
        self.own_x = np.array(state.x[self.rows])
        self.memory.record_own(k, self.own_x)
        self.step = k
        self.updates += 1

    def _evaluate(self, state: VehicleState, k: int
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        own = {name: getattr(state, name)[self.rows] for name in ('x', 'y', 'vx', 'vy')}
        sizes = (np.array(a) for a in (state.length, state.width, state.desired_speed))
        fx, fy, changed, _ = self.receivers.commands(self.memory, k, own, *sizes,
                                                     state.vehicle_id)
        return fx, fy, changed


class _Decoding:
    """decode(raw): the frame of serialized bytes, decoded once per distinct bytes."""

    def __init__(self, decode: Callable[[bytes], Any] | None) -> None:
        self._decode = decode
        self._raw: bytes | None = None
        self._decoded: Any = None
        self.decodes = 0

    def decode(self, raw: bytes) -> Any:
        """The frame serialized in ``raw`` (the previous object when the bytes repeat)."""
        if raw != self._raw:
            if self._decode is None:
                raise CavError('no frame decoder given to the evaluator')
            self._decoded = self._decode(raw)
            self._raw = raw
            self.decodes += 1
        return self._decoded


class SoloEvaluator(_Decoding):
    """One vehicle's acceleration from a frame, computed for that vehicle alone.

    Args:
        scenario: the scenario (strategy, road, time step, radio).
        decode: serialized BeaconFrame -> message (for :meth:`decode`).
        warn: where faults of an imperfect radio's memory are reported (a missed step).

    On an imperfect radio each vehicle it answers for has its own :class:`AgedView` (its
    memory), made at its first frame.
    """

    def __init__(self, scenario: Scenario,
                 decode: Callable[[bytes], Any] | None = None,
                 warn: Warn | None = None) -> None:
        super().__init__(decode)
        self.scenario = scenario
        self.time_step = scenario.measurement.time_step
        self.evaluate = accelerations_fn(scenario.strategy, scenario.road, self.time_step)
        self.evaluations = 0
        self.aged: dict[int, AgedView] | None = (
            None if scenario.radio.perfect(scenario.strategy) else {})
        self.warn = warn

    def command(self, msg: Any, vehicle_id: int) -> Answer:
        """The answer of ``vehicle_id`` to frame ``msg``."""
        if self.aged is not None:
            return self._aged_command(msg, vehicle_id)
        check_road(msg, self.scenario)
        check_radio(msg, self.scenario)
        state = frame_state(msg)
        i = positions(state.vehicle_id, np.array([vehicle_id], dtype=np.int64), msg.step)
        kind, limits = frame_kinds(msg, self.scenario, i)
        cmd = self.evaluate(state, i, kind=kind, limits=limits)
        self.evaluations += 1
        return Answer(float(cmd.fx[0]), float(cmd.fy[0]), bool(cmd.changed[0]),
                      int(cmd.unsafe_pairs[0]))

    def _aged_command(self, msg: Any, vehicle_id: int) -> Answer:
        view = self.aged.get(vehicle_id)
        if view is None:
            view = self.aged[vehicle_id] = AgedView(
                self.scenario, np.array([vehicle_id], dtype=np.int64), self.warn)
        updates = view.updates
        fx, fy, changed = view.commands(msg)
        self.evaluations += view.updates - updates
        return Answer(float(fx[0]), float(fy[0]), bool(changed[0]), 0)


class SharedEvaluator(_Decoding):
    """The accelerations of a host's vehicles, one vectorised evaluation per frame.

    Args:
        scenario: the scenario (strategy, road, time step, radio).
        vehicle_ids: the ids of the host's vehicles.
        decode: serialized BeaconFrame -> message (for :meth:`decode`).
        warn: where faults of an imperfect radio's memory are reported (a missed step).

    On an imperfect radio the host's vehicles share one :class:`AgedView` (one memory, one
    evaluation per new step).
    """

    def __init__(self, scenario: Scenario, vehicle_ids: Iterable[int],
                 decode: Callable[[bytes], Any] | None = None,
                 warn: Warn | None = None) -> None:
        super().__init__(decode)
        self.scenario = scenario
        self.time_step = scenario.measurement.time_step
        self.evaluate = accelerations_fn(scenario.strategy, scenario.road, self.time_step)
        self.ids = np.asarray(sorted(int(v) for v in vehicle_ids), dtype=np.int64)
        self._key: tuple[int, bytes] | None = None
        self._answers: dict[int, Answer] = {}
        self.evaluations = 0
        self.hits = 0
        self.aged = (None if scenario.radio.perfect(scenario.strategy)
                     else AgedView(scenario, self.ids, warn))

    def command(self, msg: Any, vehicle_id: int) -> Answer:
        """The answer of ``vehicle_id`` to frame ``msg``.

        The cache is keyed by the frame's step and the bytes of its x array, so a re-sent
        frame hits it and any other frame (another run, another state) misses it.
        """
        key = (msg.step, msg.x.tobytes())
        if key != self._key:
            if self.aged is not None:
                self._aged(msg)
            else:
                self._evaluate(msg)
            self._key = key
        else:
            self.hits += 1
        try:
            return self._answers[vehicle_id]
        except KeyError:
            raise CavError(f'vehicle_id={vehicle_id} is not one of this host\'s '
                           'vehicles') from None

    def _aged(self, msg: Any) -> None:
        updates = self.aged.updates
        fx, fy, changed = self.aged.commands(msg)
        self._answers = {v: Answer(ax, ay, c, 0) for v, ax, ay, c in zip(
            self.ids.tolist(), fx.tolist(), fy.tolist(), changed.tolist())}
        self.evaluations += self.aged.updates - updates

    def _evaluate(self, msg: Any) -> None:
        check_road(msg, self.scenario)
        check_radio(msg, self.scenario)
        state = frame_state(msg)
        idx = positions(state.vehicle_id, self.ids, msg.step)
        kind, limits = frame_kinds(msg, self.scenario, idx)
        cmd = self.evaluate(state, idx, kind=kind, limits=limits)
        self._answers = {v: Answer(ax, ay, c, u) for v, ax, ay, c, u in zip(
            self.ids.tolist(), cmd.fx.tolist(), cmd.fy.tolist(), cmd.changed.tolist(),
            cmd.unsafe_pairs.tolist())}
        self.evaluations += 1


class PoolEvaluator(SharedEvaluator):
    """The accelerations of the vehicles a pool of CAV nodes drives on an open road, where
    vehicles enter and leave: the host takes the vehicles the world gives its pool (the
    frame's ``pool`` entry equal to ``index``) as they appear in the frames, each into a
    free slot (a CAV node of the pool), and frees the slot when the vehicle has left. One
    vectorised evaluation per frame, as :class:`SharedEvaluator` (perfect radio: an open
    road has no other).

    Args:
        scenario: the scenario (an open road).
        index: this host's pool (its place in the world's ``required_hosts``).
        slots: the pool's size at the start.
        decode, warn: as :class:`SharedEvaluator`'s.

    After a frame, ``short`` is the number of the host's vehicles that found no free slot
    (the host grows its pool by at least that many and calls :meth:`grow`).
    """

    def __init__(self, scenario: Scenario, index: int, slots: int,
                 decode: Callable[[bytes], Any] | None = None,
                 warn: Warn | None = None) -> None:
        super().__init__(scenario, [], decode, warn)
        self.index = index
        self.driving: list[int | None] = [None] * slots     # slot -> vehicle id
        self.slot_of: dict[int, int] = {}                  # vehicle id -> slot
        self.waiting: list[int] = []                        # vehicles without a slot

    @property
    def short(self) -> int:
        return len(self.waiting)

    def warm_up(self) -> None:
        """Evaluate one vehicle alone on the road, so that the compiled kernel is loaded
        before the first vehicle enters. The road starts empty, so no startup handshake
        does it, and the first evaluation (~0.5 s here) would fall under the step
        timeout."""
        s = self.scenario
        length, width = s.placement.classes[0]
        one = {'x': 0.25 * s.road.length, 'y': 0.5 * s.road.width, 'vx': 25.0, 'vy': 0.0,
               'length': length, 'width': width, 'desired_speed': 30.0}
        self.evaluate(VehicleState(vehicle_id=np.zeros(1, dtype=np.int64),
                                   **{k: np.array([v]) for k, v in one.items()}),
                      np.zeros(1, dtype=np.int64))

    def update(self, msg: Any) -> None:
        """Take and free the vehicles of frame ``msg`` and evaluate them (once per frame;
        ``driving`` then says which slot drives which)."""
        key = (msg.step, msg.x.tobytes())
        if key != self._key:
            ids = frame_state(msg).vehicle_id
            pool = np.frombuffer(msg.pool, dtype=np.uint8)
            if pool.shape != ids.shape:
                raise CavError(f'the BeaconFrame of step {msg.step} gives no pool to its '
                               'vehicles (a ring\'s frame, or a malformed one): a pool '
                               'drives the vehicles of an open road')
            self._bind(ids[pool == self.index])
            if self.ids.size:
                self._evaluate(msg)
            else:
                self._answers = {}
            self._key = key

    def grow(self, slots: int) -> list[int]:
        """``slots`` more slots; the waiting vehicles take the first of them. Returns the
        new slots' indices."""
        first = len(self.driving)
        self.driving += [None] * slots
        for v in self.waiting[:slots]:
            self._take(v)
        self.waiting = self.waiting[slots:]
        return list(range(first, first + slots))

    def _bind(self, mine: np.ndarray) -> None:
        present = set(mine.tolist())
        for v in [v for v in self.slot_of if v not in present]:
            self.driving[self.slot_of.pop(v)] = None
        self.waiting = []
        for v in mine.tolist():
            if v not in self.slot_of and not self._take(v):
                self.waiting.append(v)
        self.ids = mine

    def _take(self, vehicle_id: int) -> bool:
        try:
            slot = self.driving.index(None)
        except ValueError:
            return False
        self.driving[slot] = vehicle_id
        self.slot_of[vehicle_id] = slot
        return True
