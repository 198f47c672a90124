"""What a CAV computes from a BeaconFrame: its own acceleration, and nothing else.

Pure Python + numpy (no ROS): a CAV node is a thin adapter around an evaluator.

- :class:`SoloEvaluator` (the ``vehicle`` executable): calls the compiled strategy
  (``tf_core.kernel.accelerations_fn``, the batch engine's) with ``ego=[own index]`` on the
  snapshot the frame carries, for its own vehicle only.
- :class:`SharedEvaluator` (``vehicle_host``, many CAV nodes in one process): the first
  node of the host to see frame k evaluates the accelerations of all of the host's vehicles
  in one vectorised call (``ego`` = their indices) and caches them; every node then
  publishes its own command from its own callback. The kernel gives bit-for-bit the same
  numbers for a vehicle whether it is computed alone or with others (tf_core's design;
  tested in tests/nodes/test_cav.py), so this changes speed, not results.

Both only ever read the frame: the snapshot of positions, speeds and sizes that the V2V
beacons carry. Neither has access to the world's arrays.

Frames arrive serialized (the CAV nodes subscribe with ``raw=True``) and
:meth:`SoloEvaluator.decode` turns the bytes into a message with the decoder the node
injects (rclpy's ``deserialize_message``): a host's evaluator decodes each frame once, and
its other CAV nodes get the same decoded frame for byte-identical bytes. Deserialising a
450-vehicle BeaconFrame costs ~35 us; once per CAV node it was ~30 % of a host's CPU.
"""

from __future__ import annotations

from typing import Any, Callable, Iterable

import numpy as np

from tf_core.kernel import accelerations_fn
from tf_core.params import Scenario
from tf_core.state import VehicleState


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
        scenario: the scenario (strategy, road, time step).
        decode: serialized BeaconFrame -> message (for :meth:`decode`).
    """

    def __init__(self, scenario: Scenario,
                 decode: Callable[[bytes], Any] | None = None) -> None:
        super().__init__(decode)
        self.scenario = scenario
        self.time_step = scenario.measurement.time_step
        self.evaluate = accelerations_fn(scenario.strategy, scenario.road, self.time_step)
        self.evaluations = 0

    def command(self, msg: Any, vehicle_id: int) -> tuple[float, float]:
        """(ax, ay) in m/s^2 of ``vehicle_id`` answering frame ``msg``."""
        check_road(msg, self.scenario)
        state = frame_state(msg)
        i = positions(state.vehicle_id, np.array([vehicle_id], dtype=np.int64), msg.step)
        cmd = self.evaluate(state, i)
        self.evaluations += 1
        return float(cmd.fx[0]), float(cmd.fy[0])


class SharedEvaluator(_Decoding):
    """The accelerations of a host's vehicles, one vectorised evaluation per frame.

    Args:
        scenario: the scenario (strategy, road, time step).
        vehicle_ids: the ids of the host's vehicles.
        decode: serialized BeaconFrame -> message (for :meth:`decode`).
    """

    def __init__(self, scenario: Scenario, vehicle_ids: Iterable[int],
                 decode: Callable[[bytes], Any] | None = None) -> None:
        super().__init__(decode)
        self.scenario = scenario
        self.time_step = scenario.measurement.time_step
        self.evaluate = accelerations_fn(scenario.strategy, scenario.road, self.time_step)
        self.ids = np.asarray(sorted(int(v) for v in vehicle_ids), dtype=np.int64)
        self._key: tuple[int, bytes] | None = None
        self._ax: dict[int, float] = {}
        self._ay: dict[int, float] = {}
        self.evaluations = 0
        self.hits = 0

    def command(self, msg: Any, vehicle_id: int) -> tuple[float, float]:
        """(ax, ay) in m/s^2 of ``vehicle_id`` answering frame ``msg``.

        The cache is keyed by the frame's step and the bytes of its x array, so a re-sent
        frame hits it and any other frame (another run, another state) misses it.
        """
        key = (msg.step, msg.x.tobytes())
        if key != self._key:
            self._evaluate(msg)
            self._key = key
        else:
            self.hits += 1
        try:
            return self._ax[vehicle_id], self._ay[vehicle_id]
        except KeyError:
            raise CavError(f'vehicle_id={vehicle_id} is not one of this host\'s '
                           'vehicles') from None

    def _evaluate(self, msg: Any) -> None:
        check_road(msg, self.scenario)
        state = frame_state(msg)
        idx = positions(state.vehicle_id, self.ids, msg.step)
        cmd = self.evaluate(state, idx)
        ids = self.ids.tolist()
        self._ax = dict(zip(ids, cmd.fx.tolist()))
        self._ay = dict(zip(ids, cmd.fy.tolist()))
        self.evaluations += 1
