"""Reading and writing TrafficFluid rosbag2 bags with ``rosbags`` only (no rclpy).

Shared by the recorder node (writing), ``tf_replay``/``tf_export`` and the pictures of bags
(:mod:`tf_metrics.pictures_bag`) (reading). Bags are rosbag2 version 9 (the Jazzy format),
MCAP storage by default or sqlite3, with every message definition and its Jazzy type hash
(RIHS01) stored, so ``ros2 bag info``/``ros2 bag play`` of a normal ROS 2 Jazzy install read
them (tests/e2e reads every message of a recorded bag with a second, independent reader:
the ``mcap`` packages). They are laid out as ``ros2 bag record`` lays them out, where
rosbags differs (:class:`BagWriter`): the storage file is ``<bag>_0.mcap`` (``_0.db3``), each
MCAP chunk carries the CRC-32 of its records, and metadata.yaml, the metadata embedded in
the storage file and the sqlite3 schema table all name the distribution (``jazzy``).

The tf_msgs types are registered from their ``.msg`` text, found in the ament index
(``AMENT_PREFIX_PATH``/share/tf_msgs/msg) or, failing that, in the source tree next to this
package. Reading does not need them: the definitions stored in the bag are used.
"""

from __future__ import annotations

import os
import sqlite3
from binascii import crc32
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

import numpy as np
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.rosbag2.storage_mcap import McapWriter
from rosbags.rosbag2.storage_sqlite3 import Sqlite3Writer

from tf_common import topics
from tf_common.status import STATUS_REMOVED, world_status
from tf_core.sim.record import RunRecord

# The run's topics and types, re-exported for the bag tools.
BEACONS, COMMANDS, WORLD_STATE, METRICS = (topics.BEACONS, topics.COMMANDS,
                                           topics.WORLD_STATE, topics.METRICS)
MARKERS, CLOCK, RUN_EVENTS = topics.MARKERS, topics.CLOCK, topics.RUN_EVENTS
ENTRY_EXIT = topics.ENTRY_EXIT
TOPIC_TYPES, RUN_TOPICS = topics.TOPIC_TYPES, topics.RUN_TOPICS
TF_MSGS = ('AccelCommand', 'BeaconFrame', 'EntryExit', 'Metrics', 'RunEvent', 'WorldState')
STORAGES = ('mcap', 'sqlite3')
ROS_DISTRO = 'jazzy'
COMPRESSIONS = ('none', 'zstd')
# The ring frame's place: an identity transform from the fixed frame of RViz and Foxglove
# (map) to the frame of every message of a run (ring), on /tf_static as
# static_transform_publisher offers it (reliable, transient local, depth 1).
TF_STATIC = '/tf_static'
FIXED_FRAME = 'map'
RUN_FRAME = 'ring'
TF_STATIC_QOS = {'history': 'keep_last', 'depth': 1, 'reliability': 'reliable',
                 'durability': 'transient_local'}
# MCAP chunk record: opcode (1), length (8), message start and end time, uncompressed size
# (8 each), then the uncompressed CRC-32 (4).
CHUNK_CRC_OFFSET = 33


class BagError(RuntimeError):
    """A bag cannot be written or read as asked; the message says why."""


# --- type store -----------------------------------------------------------------------------

def msg_dir() -> Path:
    """The directory of tf_msgs' ``.msg`` files (ament index first, then the source tree)."""
    for prefix in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep):
        if prefix:
            cand = Path(prefix, 'share', 'tf_msgs', 'msg')
            if (cand / 'WorldState.msg').is_file():
                return cand
    cand = Path(__file__).resolve().parents[2] / 'tf_msgs' / 'msg'
    if (cand / 'WorldState.msg').is_file():
        return cand
    raise BagError('tf_msgs .msg files not found: source scripts/env.sh (AMENT_PREFIX_PATH) '
                   'or run from the repository')


_TYPESTORE = None


def typestore():
    """The ROS 2 Jazzy type store of rosbags plus the tf_msgs types (cached)."""
    global _TYPESTORE
    if _TYPESTORE is None:
        from rosbags.typesys import Stores, get_types_from_msg, get_typestore
        store = get_typestore(Stores.ROS2_JAZZY)
        d = msg_dir()
        types: dict[str, Any] = {}
        for name in TF_MSGS:
            types.update(get_types_from_msg((d / f'{name}.msg').read_text(),
                                            f'tf_msgs/msg/{name}'))
        store.register(types)
        _TYPESTORE = store
    return _TYPESTORE


def serialize(msg: Any, msgtype: str) -> bytes:
    """CDR bytes of a rosbags message object (as rclpy would send them)."""
    return bytes(typestore().serialize_cdr(msg, msgtype))


def deserialize(data: bytes, msgtype: str) -> Any:
    """A rosbags message object from CDR bytes."""
    return typestore().deserialize_cdr(data, msgtype)


# --- writing --------------------------------------------------------------------------------

def distro() -> str:
    """The ROS distribution a bag names: $ROS_DISTRO, else jazzy (the format's)."""
    return os.environ.get('ROS_DISTRO') or ROS_DISTRO


def _named_distro(metadata: str) -> str:
    """rosbags' metadata text with the distribution instead of its own name."""
    return metadata.replace('ros_distro: rosbags', f'ros_distro: {distro()}', 1)


def _first_file(storage_path: Path, suffix: str) -> Path:
    """rosbag2's name of a bag's first storage file: <bag>/<bag>_0<suffix>."""
    bag = storage_path.parent
    return bag / f'{bag.name}_0{suffix}'


class _Mcap(McapWriter):
    """rosbags' MCAP storage as rosbag2 writes it: <bag>_0.mcap, chunk CRCs, the
    distribution in the embedded metadata."""

    def __init__(self, path: Path, compression: Any) -> None:
        super().__init__(path, compression)
        first = _first_file(self.path, '.mcap')
        os.rename(self.path, first)       # open, nothing but the header written yet
        self.path = first

    def close_chunk(self) -> None:
        start, crc = self.bio.tell(), crc32(self.chunk.bio.getvalue())
        super().close_chunk()
        end = self.bio.tell()
        self.bio.seek(start + CHUNK_CRC_OFFSET)
        self.bio.write(crc.to_bytes(4, 'little'))
        self.bio.seek(end)

    def close(self, version: int, metadata: str) -> None:
        super().close(version, _named_distro(metadata))


class _Sqlite3(Sqlite3Writer):
    """rosbags' sqlite3 storage as rosbag2 writes it: <bag>_0.db3, the distribution in the
    schema table and the embedded metadata."""

    def __init__(self, path: Path, compression: Any) -> None:
        super().__init__(path, compression)
        self.conn.close()                 # the schema only, committed: move it
        first = _first_file(self.path, '.db3')
        os.rename(self.path, first)
        self.path = first
        self.conn = sqlite3.connect(f'file:{self.path}', uri=True)
        self.cursor = self.conn.cursor()
        self.cursor.execute('UPDATE schema SET ros_distro = ?', (distro(),))

    def close(self, version: int, metadata: str) -> None:
        super().close(version, _named_distro(metadata))


class _Writer(Writer):
    """rosbags' writer with the storages above."""

    STORAGE_PLUGINS = {StoragePlugin.MCAP: _Mcap, StoragePlugin.SQLITE3: _Sqlite3}


def _qos_list(qos: Sequence[dict] | None) -> list:
    """rosbags Qos tuples from dicts {'reliability': 'reliable', 'durability': ..., ...}."""
    if not qos:
        return []
    from rosbags.interfaces import (Qos, QosDurability, QosHistory, QosLiveliness,
                                    QosReliability, QosTime)
    out = []
    for q in qos:
        out.append(Qos(
            history=QosHistory[q.get('history', 'keep_last').upper()],
            depth=int(q.get('depth', 10)),
            reliability=QosReliability[q.get('reliability', 'reliable').upper()],
            durability=QosDurability[q.get('durability', 'volatile').upper()],
            deadline=QosTime(0, 0), lifespan=QosTime(0, 0),
            liveliness=QosLiveliness[q.get('liveliness', 'automatic').upper()],
            liveliness_lease_duration=QosTime(0, 0),
            avoid_ros_namespace_conventions=False))
    return out


class BagWriter:
    """A rosbag2 bag being written: topics, raw CDR messages, periodic flush, close.

    ``flush()`` pushes what was written so far to the file (MCAP: closes the pending chunk;
    sqlite3: commits), so a killed process loses at most what came after the last flush;
    ``close()`` writes the MCAP summary (or the sqlite3 metadata table) and metadata.yaml.
    Use it as a context manager or call ``close()`` in the shutdown path.
    """

    def __init__(self, path: str | os.PathLike, storage: str = 'mcap',
                 custom_data: dict[str, str] | None = None,
                 compression: str = 'none') -> None:
        from rosbags.rosbag2 import CompressionFormat, CompressionMode
        if storage not in STORAGES:
            raise BagError(f'storage={storage!r} is invalid: accepted are '
                           + ', '.join(STORAGES))
        if compression not in COMPRESSIONS or (compression == 'zstd' and storage != 'mcap'):
            raise BagError(f'compression={compression!r} is invalid: accepted are none, '
                           'and zstd with mcap storage')
        self.path = Path(path)
        if self.path.exists():
            raise BagError(f'{self.path} exists already; a bag is never overwritten')
        self.storage = storage
        plugin = StoragePlugin.MCAP if storage == 'mcap' else StoragePlugin.SQLITE3
        self._writer = _Writer(self.path, version=9, storage_plugin=plugin)
        if compression == 'zstd':  # MCAP chunk compression, read natively by rosbag2's mcap
            self._writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
        for key, value in (custom_data or {}).items():
            self._writer.set_custom_data(str(key), str(value))
        self._writer.open()
        self._conns: dict[str, Any] = {}
        self.counts: dict[str, int] = {}
        self.closed = False

    def add_topic(self, topic: str, msgtype: str,
                  qos: Sequence[dict] | None = None) -> None:
        """Register a topic (idempotent); ``qos``: the offered QoS profiles, as dicts."""
        if topic in self._conns:
            return
        self._conns[topic] = self._writer.add_connection(
            topic, msgtype, typestore=typestore(), offered_qos_profiles=_qos_list(qos))
        self.counts[topic] = 0

    def has_topic(self, topic: str) -> bool:
        return topic in self._conns

    def write_raw(self, topic: str, timestamp_ns: int, data: bytes | memoryview) -> None:
        """Write one serialized (CDR) message of a registered topic."""
        self._writer.write(self._conns[topic], int(timestamp_ns), data)
        self.counts[topic] += 1

    def write(self, topic: str, timestamp_ns: int, msg: Any) -> None:
        """Serialize a rosbags message object and write it (the topic is added if new)."""
        msgtype = TOPIC_TYPES.get(topic) or msg.__msgtype__
        self.add_topic(topic, msgtype)
        self.write_raw(topic, timestamp_ns, serialize(msg, msgtype))

    def write_static_frame(self, child: str = RUN_FRAME, stamp_ns: int = 0) -> None:
        """Put the run's frame in the TF tree: an identity transform FIXED_FRAME -> child on
        /tf_static (tf2_msgs/msg/TFMessage), logged at ``stamp_ns``."""
        store = typestore()
        types = store.types
        tf = types['geometry_msgs/msg/TransformStamped'](
            header=header(stamp_ns, FIXED_FRAME), child_frame_id=child,
            transform=types['geometry_msgs/msg/Transform'](
                translation=types['geometry_msgs/msg/Vector3'](x=0.0, y=0.0, z=0.0),
                rotation=types['geometry_msgs/msg/Quaternion'](x=0.0, y=0.0, z=0.0, w=1.0)))
        msgtype = 'tf2_msgs/msg/TFMessage'
        self.add_topic(TF_STATIC, msgtype, qos=[TF_STATIC_QOS])
        self.write_raw(TF_STATIC, stamp_ns, serialize(types[msgtype](transforms=[tf]),
                                                      msgtype))

    def flush(self) -> None:
        """Make everything written so far durable on disk (see the class doc)."""
        storage = getattr(self._writer, 'storage', None)
        if storage is None:
            return
        if self.storage == 'mcap':
            chunk = getattr(storage, 'chunk', None)
            if chunk is not None and chunk.msgs:
                storage.close_chunk()
            storage.bio.flush()
            os.fsync(storage.bio.fileno())
        else:
            storage.conn.commit()

    def close(self) -> None:
        """Finish the bag: storage summary/index and metadata.yaml (idempotent).

        metadata.yaml names the ROS distribution as ``ros2 bag record`` does (rosbags
        writes its own name there), as the storage file's embedded copy does.
        """
        if self.closed:
            return
        self.closed = True
        self._writer.close()
        meta = self.path / 'metadata.yaml'
        meta.write_text(_named_distro(meta.read_text()))

    def __enter__(self) -> 'BagWriter':
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


# --- message objects ------------------------------------------------------------------------

def _time(ns: int):
    Time = typestore().types['builtin_interfaces/msg/Time']
    return Time(sec=int(ns // 1_000_000_000), nanosec=int(ns % 1_000_000_000))


def header(stamp_ns: int, frame_id: str = 'ring'):
    """A std_msgs/Header (rosbags object)."""
    Header = typestore().types['std_msgs/msg/Header']
    return Header(stamp=_time(stamp_ns), frame_id=frame_id)


def sim_ns(step: int, time_step: float) -> int:
    """Simulation time of a step, ns (what WorldState.header.stamp carries)."""
    return int(round(step * time_step * 1e9))


_NUMPY = {'bool': np.bool_, 'byte': np.uint8, 'char': np.uint8, 'int8': np.int8,
          'uint8': np.uint8, 'int16': np.int16, 'uint16': np.uint16, 'int32': np.int32,
          'uint32': np.uint32, 'int64': np.int64, 'uint64': np.uint64,
          'float32': np.float32, 'float64': np.float64}


def _default(spec: tuple) -> Any:
    """The zero value of a rosbags field spec (nodetype, details)."""
    from rosbags.interfaces import Nodetype
    kind, detail = spec
    if kind == Nodetype.BASE:
        name = detail[0]
        return '' if name in ('string', 'wstring') else False if name == 'bool' else (
            0.0 if name.startswith('float') else 0)
    if kind == Nodetype.NAME:
        return make_msg(detail)
    inner, size = detail
    if inner[0] == Nodetype.BASE and inner[1][0] in _NUMPY:
        return np.zeros(size if kind == Nodetype.ARRAY else 0, dtype=_NUMPY[inner[1][0]])
    return [_default(inner) for _ in range(size)] if kind == Nodetype.ARRAY else []


def make_msg(msgtype: str, **values: Any) -> Any:
    """A rosbags message object: the given fields, every other field at its zero value.

    Fields that the type (as its .msg text defines it now) does not have are dropped, so
    writers keep working while the interfaces grow.
    """
    store = typestore()
    _, fdefs = store.fielddefs[msgtype]
    kw = {name: values[name] if name in values else _default(spec) for name, spec in fdefs}
    return store.types[msgtype](**kw)


def world_state_msg(step: int, time_step: float, road_length: float, road_width: float,
                    scenario: str, seed: int, vehicle_id: np.ndarray, x: np.ndarray,
                    y: np.ndarray, vx: np.ndarray, vy: np.ndarray, length: np.ndarray,
                    width: np.ndarray, desired_speed: np.ndarray, ax: np.ndarray,
                    ay: np.ndarray, status: np.ndarray | None = None, **counters: Any):
    """A tf_msgs/WorldState rosbags object from arrays (sorted by vehicle_id).

    ``counters``: any other WorldState field (crashes, road_exits, steps, window,
    detector_x, family, safety, ...); the rest are zero.
    """
    n = len(x)
    f8 = lambda a: np.ascontiguousarray(a, dtype=np.float64)  # noqa: E731
    return make_msg(
        'tf_msgs/msg/WorldState',
        header=header(sim_ns(step, time_step)), step=int(step), time_step=float(time_step),
        road_length=float(road_length), road_width=float(road_width), scenario=str(scenario),
        seed=int(seed), vehicle_id=np.asarray(vehicle_id, dtype=np.uint32), x=f8(x), y=f8(y),
        vx=f8(vx), vy=f8(vy), length=f8(length), width=f8(width),
        desired_speed=f8(desired_speed), ax=f8(ax), ay=f8(ay),
        status=(np.zeros(n, dtype=np.uint8) if status is None
                else np.asarray(status, dtype=np.uint8)), **counters)


def clock_msg(stamp_ns: int):
    """A rosgraph_msgs/Clock rosbags object."""
    Clock = typestore().types['rosgraph_msgs/msg/Clock']
    return Clock(clock=_time(stamp_ns))


def write_batch_bag(path: str | os.PathLike, scenario_name: str, n: int, seed: int,
                    steps: int | None = None, family: str = 'paper',
                    storage: str = 'mcap', overrides: dict | None = None,
                    clock: bool = True, compression: str = 'none'):
    """Run the batch engine and write its trajectory as a bag of WorldStates (+ /clock).

    Row k of the trajectory is the state at step k; WorldState ax/ay at step k are the
    accelerations applied in the step k-1 -> k (0 at step 0), and the status marks the
    scenario's broken-down vehicles and obstacles, as the world node publishes. The run's
    settings go into each WorldState (family, safety, steps, window, detector_x, where the
    interface has them) and into metadata custom_data. Returns the engine's RunResult
    (with the trajectory).
    """
    from tf_core.params import load_scenario
    from tf_core.sim import engine, incidents
    from tf_core.sim.placement import initial_state
    sc = load_scenario(scenario_name, family=family, **(overrides or {}))
    res = engine.run(sc, n, seed, steps=steps, record=True)
    init = initial_state(sc, n, seed)
    k_steps = res.steps
    meas = sc.measurement
    custom = {'trafficfluid.scenario': sc.name, 'trafficfluid.family': family,
              'trafficfluid.n': str(n), 'trafficfluid.seed': str(seed),
              'trafficfluid.steps': str(k_steps),
              'trafficfluid.window': str(min(meas.window, k_steps)),
              'trafficfluid.detector_x': repr(sc.detector_x),
              'trafficfluid.source': 'tf_metrics.bag_io.write_batch_bag'}
    tr = res.trajectory
    none = np.zeros(init.n)
    settings = {'family': family, 'safety': sc.strategy.safety,
                'steps': k_steps, 'window': min(meas.window, k_steps),
                'detector_x': float(sc.detector_x)}
    with BagWriter(path, storage=storage, custom_data=custom, compression=compression) as bag:
        bag.add_topic(WORLD_STATE, TOPIC_TYPES[WORLD_STATE])
        if clock:
            bag.add_topic(CLOCK, TOPIC_TYPES[CLOCK])
        for k in range(k_steps + 1):
            t_ns = sim_ns(k, meas.time_step)
            ax = none if k == 0 else tr['fx'][k - 1]
            ay = none if k == 0 else tr['fy'][k - 1]
            stopped = None if k == 0 else incidents.stopped(sc, n, init.vehicle_id, k - 1)
            msg = world_state_msg(k, meas.time_step, sc.road.length, sc.road.width, sc.name,
                                  seed, init.vehicle_id, tr['x'][k], tr['y'][k], tr['vx'][k],
                                  tr['vy'][k], init.length, init.width, init.desired_speed,
                                  ax, ay, world_status(n, init.n, stopped=stopped),
                                  **settings)
            if clock:
                bag.write(CLOCK, t_ns, clock_msg(t_ns))
            bag.write(WORLD_STATE, t_ns, msg)
    return res


# --- reading --------------------------------------------------------------------------------

@dataclass
class WorldFrame:
    """One recorded WorldState, as numpy arrays (one entry per vehicle, sorted by id)."""

    bag_time_ns: int
    stamp_ns: int
    step: int
    time_step: float
    road_length: float
    road_width: float
    scenario: str
    seed: int
    vehicle_id: np.ndarray
    x: np.ndarray
    y: np.ndarray
    vx: np.ndarray
    vy: np.ndarray
    length: np.ndarray
    width: np.ndarray
    desired_speed: np.ndarray
    ax: np.ndarray
    ay: np.ndarray
    status: np.ndarray
    crashes: int
    road_exits: int
    fallback_commands: int
    rejected_commands: int
    late_commands: int
    # The run's settings, when the WorldState carries them (None otherwise or when 0/'').
    family: str | None = None
    safety: str | None = None
    run_steps: int | None = None
    run_window: int | None = None
    detector_x: float | None = None

    @property
    def n(self) -> int:
        return int(self.x.shape[0])

    def vehicle_state(self):
        """The tf_core VehicleState of this step (all vehicles, removed ones included)."""
        from tf_core.state import VehicleState
        f8 = lambda a: np.array(a, dtype=np.float64)  # noqa: E731
        return VehicleState(vehicle_id=np.asarray(self.vehicle_id, dtype=np.int64),
                            x=f8(self.x), y=f8(self.y), vx=f8(self.vx), vy=f8(self.vy),
                            length=f8(self.length), width=f8(self.width),
                            desired_speed=f8(self.desired_speed))


_ARRAYS = ('vehicle_id', 'x', 'y', 'vx', 'vy', 'length', 'width', 'desired_speed', 'ax', 'ay',
           'status')


def frame_from_msg(msg: Any, bag_time_ns: int = 0) -> WorldFrame:
    """A WorldFrame from a deserialized WorldState (rosbags or rclpy object)."""
    st = msg.header.stamp
    kw: dict[str, Any] = {}
    for name in _ARRAYS:
        kw[name] = np.asarray(getattr(msg, name))
    if getattr(msg, 'steps', 0):
        kw.update(family=str(msg.family) or None, safety=str(msg.safety) or None,
                  run_steps=int(msg.steps), run_window=int(msg.window) or None,
                  detector_x=float(msg.detector_x))
    return WorldFrame(bag_time_ns=int(bag_time_ns),
                      stamp_ns=int(st.sec) * 1_000_000_000 + int(st.nanosec),
                      step=int(msg.step), time_step=float(msg.time_step),
                      road_length=float(msg.road_length), road_width=float(msg.road_width),
                      scenario=str(msg.scenario), seed=int(msg.seed),
                      crashes=int(msg.crashes), road_exits=int(msg.road_exits),
                      fallback_commands=int(msg.fallback_commands),
                      rejected_commands=int(msg.rejected_commands),
                      late_commands=int(msg.late_commands), **kw)


METRIC_FIELDS = ('step', 'density_veh_km', 'flow_veh_h', 'space_mean_flow_veh_h',
                 'mean_speed_m_s', 'window_steps', 'detector_crossings', 'detector_x',
                 'crashes', 'road_exits', 'gap_steps', 'complete')


@dataclass(frozen=True)
class BagInfo:
    """What a bag holds: path, storage, topics with types and counts, custom data."""

    path: Path
    storage: str
    topics: dict[str, tuple[str, int]]
    custom_data: dict[str, str]
    message_count: int
    duration_ns: int


class BagReader:
    """A TrafficFluid bag opened for reading (context manager), with typed iterators."""

    def __init__(self, path: str | os.PathLike) -> None:
        from rosbags.highlevel import AnyReader
        self.path = Path(path)
        if not (self.path / 'metadata.yaml').is_file():
            raise BagError(f'{self.path} is not a rosbag2 bag (no metadata.yaml)')
        self._reader = AnyReader([self.path], default_typestore=typestore())

    def __enter__(self) -> 'BagReader':
        self._reader.open()
        return self

    def __exit__(self, *exc: object) -> None:
        self._reader.close()

    def info(self) -> BagInfo:
        import yaml
        r = self._reader
        topics = {name: (t.msgtype or '', t.msgcount) for name, t in r.topics.items()}
        meta = yaml.safe_load((self.path / 'metadata.yaml').read_text())
        meta = meta.get('rosbag2_bagfile_information', {})
        custom = {str(k): str(v) for k, v in (meta.get('custom_data') or {}).items()}
        return BagInfo(path=self.path, storage=str(meta.get('storage_identifier', '')),
                       topics=topics, custom_data=custom, message_count=r.message_count,
                       duration_ns=r.duration)

    def count(self, topic: str) -> int:
        t = self._reader.topics.get(topic)
        return 0 if t is None else t.msgcount

    def messages(self, topics: Iterable[str]) -> Iterator[tuple[str, int, Any]]:
        """(topic, bag time ns, deserialized message) in bag-time order."""
        wanted = set(topics)
        conns = [c for c in self._reader.connections if c.topic in wanted]
        if not conns:  # rosbags reads every connection when given none
            return
        for conn, t_ns, raw in self._reader.messages(connections=conns):
            yield conn.topic, t_ns, self._reader.deserialize(raw, conn.msgtype)

    def world_frames(self) -> Iterator[WorldFrame]:
        """Every recorded WorldState, as WorldFrames, in recording order."""
        for _, t_ns, msg in self.messages([WORLD_STATE]):
            yield frame_from_msg(msg, t_ns)

    def metrics(self) -> list[dict[str, Any]]:
        """Every recorded Metrics message as a dict of its fields (+ bag_time_ns, stamp_ns)."""
        out = []
        for _, t_ns, msg in self.messages([METRICS]):
            d: dict[str, Any] = {'bag_time_ns': t_ns,
                                 'stamp_ns': msg.header.stamp.sec * 1_000_000_000
                                 + msg.header.stamp.nanosec}
            for name in METRIC_FIELDS:
                v = getattr(msg, name)
                d[name] = bool(v) if name == 'complete' else v
            out.append(d)
        return out


def load_trajectory(path: str | os.PathLike, start: int | None = None,
                    stop: int | None = None, every: int = 1) -> RunRecord:
    """The WorldStates of a bag as the run's record (steps start..stop, every k-th).

    On a ring the vehicle set never changes (the world keeps removed vehicles in
    WorldState with STATUS_REMOVED). On an open road it does: the record's vehicles are
    every vehicle of the frames read, in order of id, and a vehicle's entries are NaN
    (status STATUS_REMOVED) in the rows where it is not on the road.
    """
    names = ('x', 'y', 'vx', 'vy', 'ax', 'ay', 'status')
    frames: list[WorldFrame] = []
    with BagReader(path) as bag:
        for fr in bag.world_frames():
            if start is not None and fr.step < start:
                continue
            if stop is not None and fr.step > stop:
                continue
            if (fr.step - (start or 0)) % max(1, every):
                continue
            frames.append(fr)
    if not frames:
        raise BagError(f'{path}: no WorldState in the requested steps')
    frames.sort(key=lambda fr: fr.step)
    first = frames[0]
    ids = np.unique(np.concatenate([np.asarray(fr.vehicle_id, dtype=np.int64)
                                    for fr in frames]))
    m, n = len(frames), ids.size
    stacked = {k: np.full((m, n), np.nan) for k in names[:-1]}
    stacked['status'] = np.full((m, n), STATUS_REMOVED, dtype=np.uint8)
    sizes = {k: np.full(n, np.nan) for k in ('length', 'width', 'desired_speed')}
    for row, fr in enumerate(frames):
        cols = np.searchsorted(ids, np.asarray(fr.vehicle_id, dtype=np.int64))
        for k in names:
            stacked[k][row, cols] = getattr(fr, k)
        for k, a in sizes.items():
            a[cols] = getattr(fr, k)
    return RunRecord(scenario=first.scenario, seed=first.seed, time_step=first.time_step,
                     road_length=first.road_length, road_width=first.road_width,
                     detector_x=detector_x_of(path, first.road_length, first.scenario),
                     steps=np.asarray([fr.step for fr in frames], dtype=np.int64),
                     vehicle_id=ids, origin=f'bag {path}', **sizes, **stacked)


def detector_x_of(path: str | os.PathLike, road_length: float, scenario: str) -> float:
    """The detector position of a recorded run: WorldState, Metrics, custom data, preset,
    else L/2."""
    with BagReader(path) as bag:
        info = bag.info()
        first = next(bag.world_frames(), None)
        if first is not None and first.detector_x is not None:
            return first.detector_x
        for m in reversed(bag.metrics()):
            return float(m['detector_x'])
    if 'trafficfluid.detector_x' in info.custom_data:
        return float(info.custom_data['trafficfluid.detector_x'])
    try:
        from tf_core.params import load_scenario
        det = load_scenario(scenario).measurement.detector_x
    except Exception:  # unknown scenario name: the default detector
        det = None
    return 0.5 * road_length if det is None else det % road_length


def frame_fields() -> list[str]:
    """Names of the WorldFrame fields (for exporters)."""
    return [f.name for f in fields(WorldFrame)]
