"""The named QoS profiles of the TrafficFluid runtime: the one place they are defined.

Chosen by measurement on a 2-core machine (docs/ros2_runtime.md, "QoS"):

- V2V (beacons, commands): BEST_EFFORT by default. RELIABLE was slower everywhere in
  benchmarks/bench_ros2.py (2 vehicle processes: n = 150, 67 vs 111 steps/s; n = 450,
  5.5 vs 38 steps/s, with multi-second stalls from heartbeat repair that tripped the
  step timeout 13 times in 300 steps: reliable repair storms of many writers on a
  loaded host); best effort lost
  nothing in any run here, and the lock-step world would recover a lost frame or command
  by its timeout policy (resend the frame). ``reliable`` stays available (parameter
  ``v2v_reliability``) for networks that drop packets.
- The shared command topic is KEEP_ALL on the world's side: one reader receives n commands
  per step in a burst; with KEEP_LAST(10) the reader history silently overwrote commands
  and steps never completed. Writers keep a few samples (one per step).
- WorldState: RELIABLE, KEEP_ALL on readers (the metrics node must see every step; the
  world waits for its subscribers before step 0). The writer keeps the last 3000 steps:
  with 100, a metrics node starved of CPU (two FD sweeps beside a 150-vehicle run at
  150 steps/s) fell more than 100 steps behind and lost 168 steps to the writer's history.
  Fast DDS allocates the history as it fills, so a reader that keeps up costs nothing.
- /clock: RELIABLE writer, depth 1 (matches rclpy's best-effort TimeSource readers and
  reliable tools alike). Metrics: RELIABLE, depth 10.
- Run events (the end of a run): RELIABLE, KEEP_ALL on both sides, volatile; the world
  waits for every reader's acknowledgement before it exits, so a vehicle never waits for
  an end that was lost (the V2V channel is best effort). The world's writer asserts
  liveliness (AUTOMATIC, lease LIVELINESS_LEASE_S), and so does the metrics node's
  Metrics writer: a world or metrics node that is gone without a word (SIGKILL, a crash)
  loses it within the lease (measured: 1.0 s after a SIGKILL; the DDS participant itself
  is dropped only after its 20 s lease), and the others learn the end
  (tf_common/run_end.py). Liveliness is asserted by the middleware's threads, so a node
  whose Python is busy stays alive.
- Entries and exits of an open road: RELIABLE, KEEP_ALL, volatile (one message per step
  with an entry or an exit).
- Markers: the markers node reads WorldState BEST_EFFORT, depth 1 (only the newest step
  matters; matches any writer) and writes its MarkerArray RELIABLE, depth 1.
- The recorder reads every topic KEEP_ALL (:func:`recorder_reader`): reliable, except the
  V2V topics, read best effort so that they match either V2V reliability. A best-effort
  reader that falls behind loses what the transport and its history cannot hold, so every
  node process runs with a Fast DDS profile that makes both large (fastdds.xml,
  :func:`middleware_profile`): a recorder starved of CPU then lost 0 commands where
  it had lost 4652 of 180,000 (n = 300, 2 hosts, 600 steps, load ~6 on 2 cores). Making
  the command writers reliable instead (the recorder the only reliable reader) was far
  worse: 3.1 steps/s instead of ~34, frames re-sent, and still 28,883 commands lost.
"""

from __future__ import annotations

import os
from pathlib import Path

from rclpy.duration import Duration
from rclpy.qos import DurabilityPolicy, HistoryPolicy, LivelinessPolicy, QoSProfile, \
    ReliabilityPolicy

V2V_RELIABILITY = ('best_effort', 'reliable')
DEFAULT_V2V_RELIABILITY = 'best_effort'
# Samples a vehicle's command writer keeps (it publishes one per step; a resend of a frame
# makes a second one for the same step).
COMMAND_WRITER_DEPTH = 8
# A vehicle needs the newest frame only; frames come one per step in lock step.
BEACON_READER_DEPTH = 2
WORLD_STATE_WRITER_DEPTH = 3000
# Lease of the liveliness the world's RunEvent writer and the metrics node's Metrics writer
# assert (s); readers request the same.
LIVELINESS_LEASE_S = 1.0


def _reliability(name: str) -> ReliabilityPolicy:
    if name not in V2V_RELIABILITY:
        raise ValueError(f'v2v_reliability={name!r} is invalid: accepted are '
                         + ', '.join(V2V_RELIABILITY))
    return (ReliabilityPolicy.RELIABLE if name == 'reliable'
            else ReliabilityPolicy.BEST_EFFORT)


def beacon_writer(reliability: str = DEFAULT_V2V_RELIABILITY) -> QoSProfile:
    """The world's BeaconFrame writer."""
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                      reliability=_reliability(reliability),
                      durability=DurabilityPolicy.VOLATILE)


def beacon_reader(reliability: str = DEFAULT_V2V_RELIABILITY) -> QoSProfile:
    """A CAV's BeaconFrame reader."""
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=BEACON_READER_DEPTH,
                      reliability=_reliability(reliability),
                      durability=DurabilityPolicy.VOLATILE)


def command_writer(reliability: str = DEFAULT_V2V_RELIABILITY) -> QoSProfile:
    """A CAV's AccelCommand writer."""
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=COMMAND_WRITER_DEPTH,
                      reliability=_reliability(reliability),
                      durability=DurabilityPolicy.VOLATILE)


def command_reader(reliability: str = DEFAULT_V2V_RELIABILITY) -> QoSProfile:
    """The world's reader of the shared command topic: KEEP_ALL (never depth < n)."""
    return QoSProfile(history=HistoryPolicy.KEEP_ALL,
                      reliability=_reliability(reliability),
                      durability=DurabilityPolicy.VOLATILE)


WORLD_STATE_WRITER = QoSProfile(history=HistoryPolicy.KEEP_LAST,
                                depth=WORLD_STATE_WRITER_DEPTH,
                                reliability=ReliabilityPolicy.RELIABLE,
                                durability=DurabilityPolicy.VOLATILE)
WORLD_STATE_READER = QoSProfile(history=HistoryPolicy.KEEP_ALL,
                                reliability=ReliabilityPolicy.RELIABLE,
                                durability=DurabilityPolicy.VOLATILE)
CLOCK_WRITER = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                          reliability=ReliabilityPolicy.RELIABLE,
                          durability=DurabilityPolicy.VOLATILE)
_LEASE = Duration(seconds=LIVELINESS_LEASE_S)
METRICS_WRITER = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                            reliability=ReliabilityPolicy.RELIABLE,
                            durability=DurabilityPolicy.VOLATILE,
                            liveliness=LivelinessPolicy.AUTOMATIC,
                            liveliness_lease_duration=_LEASE)
METRICS_READER = METRICS_WRITER
RUN_EVENTS = QoSProfile(history=HistoryPolicy.KEEP_ALL,
                        reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.VOLATILE,
                        liveliness=LivelinessPolicy.AUTOMATIC,
                        liveliness_lease_duration=_LEASE)
# An open road's entries and exits: every one matters to who reads them (a recorder, a
# user's tool); a step has at most a few.
ENTRY_EXIT = QoSProfile(history=HistoryPolicy.KEEP_ALL,
                        reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.VOLATILE)
MARKERS_STATE_READER = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                                  reliability=ReliabilityPolicy.BEST_EFFORT,
                                  durability=DurabilityPolicy.VOLATILE)
MARKERS_WRITER = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                            reliability=ReliabilityPolicy.RELIABLE,
                            durability=DurabilityPolicy.VOLATILE)


def recorder_reader(reliability: ReliabilityPolicy, durability: DurabilityPolicy,
                    depth: int = 0) -> QoSProfile:
    """The recorder's reader of one topic: KEEP_ALL when ``depth`` is 0, else KEEP_LAST."""
    return QoSProfile(history=HistoryPolicy.KEEP_ALL if depth <= 0 else HistoryPolicy.KEEP_LAST,
                      depth=max(depth, 1), reliability=reliability, durability=durability)


def middleware_profile() -> None:
    """Give this process the Fast DDS profile of the runtime (fastdds.xml: larger transport
    queues and reader histories), unless another middleware or a profile file of the
    user's is set. Call before rclpy.init."""
    rmw = os.environ.get('RMW_IMPLEMENTATION', 'rmw_fastrtps_cpp')
    mine = (os.environ.get('FASTRTPS_DEFAULT_PROFILES_FILE')
            or os.environ.get('FASTDDS_DEFAULT_PROFILES_FILE'))
    if rmw.startswith('rmw_fastrtps') and not mine:
        os.environ['FASTRTPS_DEFAULT_PROFILES_FILE'] = str(Path(__file__).with_name('fastdds.xml'))
