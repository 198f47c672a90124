"""``recorder``: write every topic of a TrafficFluid run into a rosbag2 bag (via rosbags).

The stand-in for ``ros2 bag record`` where rosbag2 is not installed (ROS 2 from PyPI). Raw
CDR bytes are written as received (no deserialisation), with each topic's message
definition and type hash, so the bag reads in ``ros2 bag info``/``ros2 bag play``. Each
message is logged at the simulation time of its step (``log_time``), so a bag's timeline
(Foxglove's, ``ros2 bag play``'s) is the time of its stamps and of /clock; with the markers
recorded, the bag also holds the ring frame's place in the TF tree (an identity transform
map -> ring on /tf_static, :meth:`tf_metrics.bag_io.BagWriter.write_static_frame`), so a
viewer with the fixed frame map shows the markers as they are.

Stopping: SIGINT (Ctrl-C) and SIGTERM only note the signal (no write is torn in two); the
recorder takes what is already queued for DRAIN_S more, closes the bag (MCAP summary or
sqlite3 commit, metadata.yaml) and exits 0. Every ``flush_period_s`` what was written is
flushed to disk, so even a SIGKILL loses at most that much (the bag then needs
``ros2 bag reindex``, or ``mcap recover`` for MCAP). ``stop_at_end`` makes the recorder
finish by itself after the world's end-of-run RunEvent, ``stop_at_step`` >= 0 once it has
recorded that WorldState step: what was sent before is in the bag, however far behind the
recorder ran. With ``stop_at_end`` the end is any end of :mod:`tf_common.run_end` (a
RunEvent, or the world gone): the recorder closes the bag once nothing arrived for
``stop_grace_s`` and exits 0.

Parameters (read-only; invalid values: one-line error, exit 2 before spinning):
    topics (string[]): topics to record; default: every topic of a run
        (tf_common.topics.RUN_TOPICS).
    bag_path (string): the bag directory to create; default results/bags/run_<time>.
    storage (string): mcap (default) or sqlite3.
    compression (string): none (default) or zstd (MCAP chunk compression).
    qos_reliability (string): auto (default): the run's topics are subscribed at once,
        reliable, except beacons and commands, best effort (matching either V2V
        reliability); other topics when their first publishers appear, like ros2 bag
        record (reliable unless one of them is best effort). Or reliable, best_effort.
    qos_depth (int): history depth; 0 (default) = KEEP_ALL.
    flush_period_s (double): flush interval, s (default 1.0; 0 = only at close).
    stop_at_step (int): finish stop_grace_s after recording this WorldState step (default
        -1: never), so that the Metrics and markers of the last step get in too.
    stop_at_end (bool): finish at the end of the run: a RunEvent of the world (finished,
        failed, stopped) or the world gone (tf_common/run_end.py), once nothing arrived
        for stop_grace_s (default false).
    stop_grace_s (double): see stop_at_step and stop_at_end (default 1.0).
    gone_after_s (double): with stop_at_end, the world is gone after this long without
        liveliness (default 4.0).
    custom_data (string[]): "key=value" pairs stored in metadata.yaml custom_data.
    status_period_s (double): progress log interval, s (default 10; 0 = off).
    log_time (string): stamp (default): each message is logged at the time it starts
        with (a Header's stamp: the simulation time of its step; /clock's time), other
        messages (the markers) at the newest such time recorded; receive: the node's
        clock when it arrives, as ros2 bag record (wall time, or /clock with
        use_sim_time).
    wait_for_publishers (string[]): "topic=count" pairs (default none): the WorldState
        subscription is made only once each topic has that many matched publishers (or
        after wait_timeout_s, with a warning). A world that waits for this recorder as a
        WorldState reader (required_state_readers) then starts only when the recorder
        receives from every vehicle and node, so the bag holds every command from step 0.
    executor (string): events | single (default events).
    wait_timeout_s (double): see wait_for_publishers (default 30.0, > 0).
"""

from __future__ import annotations

import importlib
import signal
import sys
import time
from collections import Counter
from functools import partial
from pathlib import Path
from typing import Any

from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.task import Future

from tf_common import qos, topics
from tf_common.cdr import header_step, leading_stamp_ns
from tf_common.node_params import NodeParameterError, declare
from tf_common.run_end import End, RunEnd
from tf_common.run_watch import RunWatch, declare_gone_after
from tf_common.runtime import EXECUTORS, resolve, run_main
from tf_common.status import EXIT_FAILURE, EXIT_OK

from . import bag_io

RELIABILITIES = ('auto', 'reliable', 'best_effort')
LOG_TIMES = ('stamp', 'receive')
# The run's topics whose messages start with a Time: a Header's stamp, or /clock's.
STAMPED = tuple(t for t in topics.RUN_TOPICS if t != topics.MARKERS)
DRAIN_S = 0.3   # after a signal: what is queued by then is still written
# In auto mode, the V2V topics are read best effort: that matches their writers whether the
# run's v2v_reliability is best_effort (the default) or reliable.
AUTO_BEST_EFFORT = (topics.BEACONS, topics.COMMANDS)


def _msg_class(msgtype: str) -> Any:
    """The rclpy message class of 'pkg/msg/Type'."""
    pkg, kind, name = msgtype.split('/')
    return getattr(importlib.import_module(f'{pkg}.{kind}'), name)


def _qos_dict(q: QoSProfile) -> dict[str, Any]:
    return {'history': 'keep_all' if q.history == HistoryPolicy.KEEP_ALL else 'keep_last',
            'depth': int(q.depth),
            'reliability': ('best_effort' if q.reliability == ReliabilityPolicy.BEST_EFFORT
                            else 'reliable'),
            'durability': ('transient_local' if q.durability == DurabilityPolicy.TRANSIENT_LOCAL
                           else 'volatile')}


class Recorder(Node):
    """Subscribes to the configured topics (raw) and writes them into one bag."""

    def __init__(self, done: Future | None = None, **kwargs: Any) -> None:
        super().__init__('recorder', **kwargs)
        self.done_future = done if done is not None else Future()
        p = partial(declare, self)
        self.topics = p('topics', list(topics.RUN_TOPICS), 'topic names', kind=tuple)
        bag_path = p('bag_path', '', 'a path that does not exist yet ("" = results/bags/...)')
        storage = p('storage', 'mcap', 'one of ' + ', '.join(bag_io.STORAGES),
                    check=lambda v: v in bag_io.STORAGES)
        compression = p('compression', 'none', 'none, and zstd with mcap storage',
                        check=lambda v: v == 'none' or (v == 'zstd' and storage == 'mcap'))
        self.reliability = p('qos_reliability', 'auto', 'one of ' + ', '.join(RELIABILITIES),
                             check=lambda v: v in RELIABILITIES)
        self.depth = p('qos_depth', 0, 'an integer >= 0 (0 = keep all)',
                       check=lambda v: v >= 0)
        self.flush_period = p('flush_period_s', 1.0, '>= 0 s (0 = only at close)',
                              check=lambda v: v >= 0, kind=float)
        self.stop_at_step = p('stop_at_step', -1, 'an integer >= -1 (-1 = never)',
                              check=lambda v: v >= -1)
        self.stop_at_end = p('stop_at_end', False, 'true or false')
        self.stop_grace = p('stop_grace_s', 1.0, '>= 0 s', check=lambda v: v >= 0,
                            kind=float)
        gone_after_s = declare_gone_after(self)
        custom = p('custom_data', [''], '"key=value" strings', kind=tuple)
        self.status_period = p('status_period_s', 10.0, '>= 0 s (0 = off)',
                               check=lambda v: v >= 0, kind=float)
        self.wait_for = self._parse_wait(
            p('wait_for_publishers', [''], '"topic=count" strings', kind=tuple))
        self.wait_timeout = p('wait_timeout_s', 30.0, '> 0 s', check=lambda v: v > 0,
                              kind=float)
        self.executor_kind = p('executor', 'events', 'one of ' + ', '.join(EXECUTORS),
                               check=lambda v: v in EXECUTORS)
        self.log_time = p('log_time', 'stamp', 'one of ' + ', '.join(LOG_TIMES),
                          check=lambda v: v in LOG_TIMES)
        if not bag_path:
            bag_path = str(Path('results', 'bags', time.strftime('run_%Y%m%d_%H%M%S')))
        Path(bag_path).parent.mkdir(parents=True, exist_ok=True)
        data = dict(kv.split('=', 1) for kv in custom if '=' in kv)
        data.setdefault('trafficfluid.recorder', 'tf_metrics recorder')
        try:
            self.bag = bag_io.BagWriter(bag_path, storage=storage, custom_data=data,
                                        compression=compression)
        except bag_io.BagError as err:
            raise NodeParameterError(f'bag_path={bag_path!r} is invalid: {err}') from None
        if topics.MARKERS in self.topics:
            self.bag.write_static_frame()
        self.newest_stamp_ns = 0      # the newest message time of a stamped topic
        self.subs: dict[str, Any] = {}
        self._told_incompatible: set[str] = set()
        self.sub_qos: dict[str, tuple[ReliabilityPolicy, DurabilityPolicy]] = {}
        self.types: dict[str, str] = {t: topics.TOPIC_TYPES[t] for t in self.topics
                                      if t in topics.TOPIC_TYPES}
        self.last_step = -1
        self.command_steps: Counter = Counter()   # commands recorded per step
        self.world_count = 0
        self.closed = False
        self.finish_at: float | None = None
        self.run_end: End | None = None
        self.watch = (RunWatch(self, self.done_future,
                               RunEnd(gone_after_s, drain_s=self.stop_grace),
                               on_end=self._run_ended) if self.stop_at_end else None)
        self.signal: int | None = None
        self._last_flush = time.monotonic()
        self._last_status = time.monotonic()
        self._t_first: float | None = None
        self._t_last = 0.0
        self._t_wait = time.monotonic()
        self._held = {topics.WORLD_STATE} if self.wait_for else set()
        for topic in self.topics:
            self._ensure_subscription(topic)
        self.timer = self.create_timer(0.1, self._tick)
        waiting = (f'; WorldState once the publishers are matched: {self._wait_status()}'
                   if self._held else '')
        self.get_logger().info(f'recording {len(self.topics)} topics into {bag_path} '
                               f'({storage}){waiting}')

    def _parse_wait(self, pairs: list[str]) -> dict[str, int]:
        wait: dict[str, int] = {}
        for pair in pairs:
            topic, _, count = pair.partition('=')
            if (topic not in self.topics or topic == topics.WORLD_STATE
                    or not count.isdigit() or int(count) < 1):
                raise NodeParameterError(
                    f'wait_for_publishers entry {pair!r} is invalid: accepted is '
                    '"topic=count", a recorded topic other than '
                    f'{topics.WORLD_STATE} and a count >= 1')
            wait[topic] = int(count)
        if wait and topics.WORLD_STATE not in self.topics:
            raise NodeParameterError(
                'wait_for_publishers holds back the WorldState subscription: '
                f'{topics.WORLD_STATE} must be among the topics')
        return wait

    def _matched(self, topic: str) -> int:
        sub = self.subs.get(topic)
        return 0 if sub is None else sub.get_publisher_count()

    def _wait_status(self) -> str:
        return ', '.join(f'{t} {self._matched(t)}/{c}' for t, c in self.wait_for.items())

    def _release_world_state(self) -> None:
        """Subscribe to WorldState once every wait_for_publishers count is met (or timed
        out)."""
        if all(self._matched(t) >= c for t, c in self.wait_for.items()):
            self.get_logger().info(f'publishers matched ({self._wait_status()}): '
                                   'subscribing to WorldState')
        elif time.monotonic() - self._t_wait > self.wait_timeout:
            self.get_logger().warning(
                f'after wait_timeout_s={self.wait_timeout:g}: {self._wait_status()}; '
                'subscribing to WorldState anyway (the missing publishers\' messages '
                'are not recorded until they are matched)')
        else:
            return
        self._held.clear()
        self._ensure_subscription(topics.WORLD_STATE)

    # --- subscriptions ----------------------------------------------------------------------
    def _wanted_qos(self, topic: str) -> tuple[ReliabilityPolicy, DurabilityPolicy] | None:
        """The QoS to subscribe with; None (auto mode) while an unknown topic has no
        publisher yet."""
        if self.reliability == 'reliable':
            return ReliabilityPolicy.RELIABLE, DurabilityPolicy.VOLATILE
        if self.reliability == 'best_effort':
            return ReliabilityPolicy.BEST_EFFORT, DurabilityPolicy.VOLATILE
        if topic in AUTO_BEST_EFFORT:
            return ReliabilityPolicy.BEST_EFFORT, DurabilityPolicy.VOLATILE
        if topic in topics.TOPIC_TYPES:
            return ReliabilityPolicy.RELIABLE, DurabilityPolicy.VOLATILE
        infos = self.get_publishers_info_by_topic(topic)
        if not infos:
            return None
        rel = (ReliabilityPolicy.RELIABLE
               if all(i.qos_profile.reliability == ReliabilityPolicy.RELIABLE for i in infos)
               else ReliabilityPolicy.BEST_EFFORT)
        dur = (DurabilityPolicy.TRANSIENT_LOCAL
               if all(i.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL
                      for i in infos)
               else DurabilityPolicy.VOLATILE)
        return rel, dur

    def _ensure_subscription(self, topic: str) -> None:
        """Subscribe once the topic's type (and, for other topics in auto mode, a
        publisher) is known.

        Subscriptions are never re-created while spinning (a subscription destroyed under
        the EventsExecutor crashed rclpy 7.1.6, and a late subscription misses messages):
        a publisher that appears later with QoS the subscription cannot match (best
        effort after reliable ones) is reported, not recorded.
        """
        if topic in self._held:
            return
        if topic in self.subs:
            if self.reliability == 'auto' and topic not in self._told_incompatible:
                wanted = self._wanted_qos(topic)
                if wanted is not None and wanted[0] != self.sub_qos[topic][0]:
                    self._told_incompatible.add(topic)
                    self.get_logger().warning(
                        f'{topic}: a publisher with other reliability appeared after the '
                        'recorder subscribed; its messages are not recorded (start the '
                        'recorder with -p qos_reliability:=best_effort to take all)')
            return
        if topic not in self.types:
            found = dict(self.get_topic_names_and_types()).get(topic)
            if not found:
                return
            self.types[topic] = found[0]
        wanted = self._wanted_qos(topic)
        if wanted is None:
            return
        rel, dur = wanted
        self.subs[topic] = self.create_subscription(
            _msg_class(self.types[topic]), topic, self._callback(topic),
            qos.recorder_reader(rel, dur, self.depth), raw=True)
        self.sub_qos[topic] = wanted

    def _register(self, topic: str) -> None:
        """Add the topic to the bag (once), with its publishers' offered QoS as of now (none
        known once a signal has shut the context down)."""
        if not self.bag.has_topic(topic):
            offered = ([_qos_dict(i.qos_profile)
                        for i in self.get_publishers_info_by_topic(topic)]
                       if self.context.ok() else [])
            self.bag.add_topic(topic, self.types[topic], qos=offered)

    def _callback(self, topic: str):
        stamped = topic in STAMPED
        is_world = topic == topics.WORLD_STATE
        is_command = topic == topics.COMMANDS

        def cb(raw: bytes) -> None:
            if self.closed:
                return
            try:
                take(raw)
            except Exception as err:  # noqa: BLE001 - callbacks must never raise (runtime)
                self.get_logger().error(f'{topic}: {type(err).__name__}: {err}')
                resolve(self.done_future, EXIT_FAILURE)

        def take(raw: bytes) -> None:
            self._register(topic)
            if self.log_time == 'receive':
                t_ns = self.get_clock().now().nanoseconds
            elif stamped:
                t_ns = leading_stamp_ns(raw)
                self.newest_stamp_ns = max(self.newest_stamp_ns, t_ns)
            else:
                t_ns = self.newest_stamp_ns
            self.bag.write_raw(topic, t_ns, raw)
            self._t_last = time.monotonic()
            if is_world:
                self.last_step = header_step(raw)
            if self.watch is not None:   # of a step: the end's line then says which
                self.watch.heard(self.last_step if is_world else None)
            if self._t_first is None:
                self._t_first = self._t_last
            if is_command:
                self.command_steps[header_step(raw)] += 1
            elif is_world:
                self.world_count += 1
                if 0 <= self.stop_at_step <= self.last_step and self.finish_at is None:
                    self.finish_at = time.monotonic() + self.stop_grace
        return cb

    def _run_ended(self, end: End) -> int:
        """stop_at_end: the run is over (the watch waited for stop_grace_s of quiet)."""
        self.run_end = end
        return EXIT_OK

    def finished(self) -> bool:
        """True once a stop (stop_at_step, stop_at_end, a signal) is due and its grace is over."""
        return self.finish_at is not None and time.monotonic() >= self.finish_at

    # --- housekeeping -----------------------------------------------------------------------
    def _tick(self) -> None:
        if self.closed:
            return
        if self.signal is not None and self.finish_at is None:
            self.finish_at = time.monotonic() + DRAIN_S
        if self.finished():
            resolve(self.done_future, EXIT_OK)
            return
        for topic in self.topics:
            self._ensure_subscription(topic)
        if self._held:
            self._release_world_state()
        now = time.monotonic()
        if self.flush_period > 0 and now - self._last_flush >= self.flush_period:
            self.bag.flush()
            self._last_flush = now
        if self.status_period > 0 and now - self._last_status >= self.status_period:
            self._last_status = now
            self.get_logger().info(self.status())

    def status(self) -> str:
        if self._held:
            return f'waiting for publishers before WorldState: {self._wait_status()}'
        total = sum(self.bag.counts.values())
        rate = ''
        if self._t_first is not None and self._t_last > self._t_first:
            rate = f' ({total / (self._t_last - self._t_first):.0f}/s while receiving)'
        return (f'{total} messages{rate}, {self.world_count} WorldStates, '
                f'last step {self.last_step}')

    def close(self) -> None:
        """Close the bag (idempotent); later messages are dropped."""
        self.closed = True
        for topic in self.subs:  # listed even when empty, as ros2 bag record lists them
            self._register(topic)
        self.bag.close()
        short = self.short_command_steps()
        if short:
            self.get_logger().warning(
                f'{topics.COMMANDS}: {len(short)} step(s) have fewer commands than the '
                f'most recorded for a step (steps {short[0]}..{short[-1]}): a vehicle host '
                'discovered after the run started is missing there (WorldState is '
                'complete; the world waits for its state readers)')

    def short_command_steps(self) -> list[int]:
        """Steps with fewer recorded commands than the fullest step."""
        if not self.command_steps:
            return []
        full = max(self.command_steps.values())
        return sorted(k for k, c in self.command_steps.items() if c < full)


def _note_signal(node: Recorder, signum: int) -> None:
    """SIGINT/SIGTERM: finish after DRAIN_S (the timer acts on it, between callbacks)."""
    node.signal = signum


def _close(node: Recorder) -> None:
    """Close the bag and say what it holds (also after a signal)."""
    why = (f'signal {signal.Signals(node.signal).name}' if node.signal is not None
           else f'the run ended ({node.run_end.ending.value})' if node.run_end is not None
           else f'step {node.last_step} reached' if node.finished() else 'stopped')
    node.close()
    if node.context.ok():
        node.get_logger().info(f'{why}; bag closed: {node.status()}')
    print(f'recorder: closed {node.bag.path}: {node.status()}', flush=True)


def main(args: list[str] | None = None) -> int:
    return run_main('recorder', lambda done: Recorder(done=done), _note_signal, args,
                    on_stop=_close)


if __name__ == '__main__':
    sys.exit(main())
