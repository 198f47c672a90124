"""A CAV node: BeaconFrame in, its own AccelCommand out.

The node subscribes to the V2V channel (``/trafficfluid/v2v/beacons``), computes its own
acceleration from the frame with the compiled strategy (``tf_core.model.kernel``, ego = its index)
(through an evaluator of :mod:`tf_vehicle.cav`; it has no other input) and publishes one
AccelCommand for the frame's step on ``/trafficfluid/vehicles/commands``, stamped with the
frame's simulation time, with what its safety filter did (the batch engine's counts). A
re-sent frame is answered again (the world counts the repeat as
a second answer, not a duplicate). The end of the run comes on the reliable
/trafficfluid/world/events (a
RunEvent; :mod:`tf_common.run_end`): FINISHED ends the node with exit 0, FAILED with exit
1, STOPPED (the world got a signal) with exit 3; a world gone without a word (its RunEvent
writer's liveliness lost for ``gone_after_s``) with exit 1. A
frame that does not carry the node's vehicle id, or carries another road than the
scenario's, is an error (logged, exit 1); so is ``frame_timeout_s`` without any frame
(no world, or another ROS_DOMAIN_ID or V2V reliability). One INFO line says when the node
joins a run (its first frame) and one when the run ends.

Executable ``vehicle``: one CAV per process, e.g.

    ros2 run tf_vehicle vehicle --ros-args -p vehicle_id:=7 -p scenario:=nominal_nudging

Its node is named ``cav_<id>`` (e.g. ``cav_007``) unless remapped. Many CAVs in one process:
``vehicle_host`` (:mod:`tf_vehicle.vehicle_host`) creates these nodes itself.

Parameters (read-only; invalid values: one-line error, exit 2 before spinning):
    vehicle_id (int): the vehicle, in [0, 2^32 - 1] (required, unless entry is given).
    entry (str): open roads: the boundary (upstream, ramp1, ...) where this CAV asks to
        enter; its vehicle id comes when it enters (tf_vehicle/entering.py) [''].
    length, width (float, m), desired_speed (float, m/s): open roads, with entry: the
        vehicle [Table 1's first class, 3.2 x 1.6; the placement's vd_min, 25.0].
    scenario (str), family (str), safety (str): the strategy, as the world's
        [nominal_nudging, paper, true].
    v2v_reliability (str): best_effort | reliable, as the world's [best_effort].
    v2v_range, v2v_loss, v2v_latency, v2v_loss_model, v2v_burst, v2v_hold: the V2V radio,
        as the world's [a perfect radio]. On an imperfect one the node keeps its memory of
        the beacons the frames delivered to it (tf_vehicle.cav.AgedView).
    frame_timeout_s (float): exit 1 after this long without a BeaconFrame [120.0]
        (the ``vehicle`` executable; a host declares it for all of its CAVs).
    gone_after_s (float): exit 1 when the world, once alive, showed no liveliness this
        long [4.0] (likewise).
    executor (str): events | single [events] (the ``vehicle`` executable only).
    use_sim_time (bool): the node's clock follows /clock [false]. Commands carry the
        frame's stamp either way.
"""

from __future__ import annotations

import os
import socket
import sys
import time
from functools import partial
from typing import Callable

import numpy as np
from rclpy.node import Node
from rclpy.serialization import deserialize_message
from rclpy.task import Future
from tf_msgs.msg import AccelCommand, BeaconFrame

from tf_common import qos, topics
from tf_common.node_params import UINT32_MAX, NodeParameterError, declare, declare_run, \
    scenario_of
from tf_common.profile import Profile
from tf_common.run_end import End, Ending, RunEnd
from tf_common.run_watch import RunWatch, declare_gone_after
from tf_common.runtime import EXECUTORS, resolve, run_main
from tf_common.status import EXIT_FAILURE

from .cav import CavError, SharedEvaluator, SoloEvaluator
from .entering import Entering

FRAME_ID = 'ring'


def decode_frame(raw: bytes) -> BeaconFrame:
    """A BeaconFrame from its serialized bytes."""
    return deserialize_message(raw, BeaconFrame)


def failure(err: Exception) -> str:
    """The error line of a frame's callback that failed: a CavError's own text (the frame
    cannot be answered), else an internal error."""
    return str(err) if isinstance(err, CavError) else (
        f'internal error: {type(err).__name__}: {err}')


def frame_ids(msg: BeaconFrame) -> list[int]:
    """The vehicle ids of a frame."""
    return np.frombuffer(msg.vehicle_id, dtype=np.uint32).tolist()


def cav_name(vehicle_id: int) -> str:
    """The node name of a vehicle: cav_007."""
    return f'cav_{vehicle_id:03d}'


def declare_frame_timeout(node: Node) -> float:
    """Declare ``frame_timeout_s`` (see the module docstring)."""
    return declare(node, 'frame_timeout_s', 120.0, '> 0 s',
                   'Exit 1 after this long without a BeaconFrame.',
                   check=lambda v: v > 0, kind=float)


def vehicle_watch(node: Node, done: Future,
                  on_end: Callable[[End], int | None] | None = None) -> RunWatch:
    """The end of the run for a vehicle process (the ``vehicle`` node's own, or the host's
    for all of its CAV nodes, which report every frame with ``heard``): declares
    ``frame_timeout_s`` and ``gone_after_s``; ``on_end`` as RunWatch's."""
    end = RunEnd(declare_gone_after(node), silence_s=declare_frame_timeout(node),
                 heard_what='BeaconFrame', silence_param='frame_timeout_s')
    return RunWatch(node, done, end, on_end)


class CavNode(Node):
    """One connected automated vehicle (see the module docstring).

    Args:
        name: node name (default ``cav``).
        evaluator: a SharedEvaluator of the host; None = a SoloEvaluator of its own.
        slot: a slot of a host's pool (tf_vehicle.cav.PoolEvaluator): the node drives the
            vehicle the pool gives it in each frame, none while the slot is free; it has no
            ``vehicle_id`` parameter and no frame reader (the host reads the frame and
            calls :meth:`answer`); None = the node's own vehicle (``vehicle_id``).
        done: future completed with the exit status when the node must stop.
        watch: the host's RunWatch; None = the node is a process of its own (the
            ``vehicle`` executable): it declares ``executor``, ``frame_timeout_s`` and
            ``gone_after_s`` and watches the run itself (:func:`vehicle_watch`).
        node_kwargs: rclpy Node arguments (context, parameter_overrides, ...).
    """

    def __init__(self, name: str = 'cav', *, evaluator: SharedEvaluator | None = None,
                 done: Future | None = None, profile: Profile | None = None,
                 watch: RunWatch | None = None, slot: int | None = None,
                 **node_kwargs) -> None:
        super().__init__(name, **node_kwargs)
        self.done = done if done is not None else Future()
        self.prof = profile
        p = partial(declare, self)
        # a slot of a host's pool (an open road) drives whichever vehicle the pool gives it
        self.slot = slot
        # a CAV started by hand on an open road: its vehicle id comes when it enters
        self.entry = p('entry', '', "a boundary of the open road (upstream, ramp1, ...), or "
                       "'' for a vehicle_id", 'Open roads: the boundary where this CAV asks '
                       'to enter (tf_vehicle/entering.py).') if watch is None else ''
        self.vehicle_id = None if slot is not None or self.entry else p(
            'vehicle_id', None, f'an integer in [0, {UINT32_MAX}]', 'The vehicle id.',
            check=lambda v: 0 <= v <= UINT32_MAX, kind=int)
        run = declare_run(self)
        self.scenario, _, _ = scenario_of(run)
        if self.entry and self.scenario.road.kind != 'open':
            raise NodeParameterError(f'entry={self.entry!r} is invalid on a ring (scenario='
                                     f'{self.scenario.name!r}): accepted only on an open road'
                                     '; a ring\'s CAV takes vehicle_id')
        size = self.scenario.placement.classes[0]
        vehicle = dict(
            length=p('length', size[0], '> 0 m', 'Open roads, entry: the length.',
                     check=lambda v: v > 0, kind=float),
            width=p('width', size[1], '> 0 m', 'Open roads, entry: the width.',
                    check=lambda v: v > 0, kind=float),
            desired_speed=p('desired_speed', self.scenario.placement.vd_min, '> 0 m/s',
                            'Open roads, entry: the desired speed.', check=lambda v: v > 0,
                            kind=float)) if self.entry else {}
        self.entering: Entering | None = None
        if watch is None:
            self.executor_kind = p('executor', 'events', 'one of ' + ', '.join(EXECUTORS),
                                   check=lambda v: v in EXECUTORS)
            watch = vehicle_watch(self, self.done, self._on_end)
        self.watch = watch
        self.evaluator = (evaluator if evaluator is not None
                          else SoloEvaluator(self.scenario, decode_frame,
                                             warn=self.get_logger().warning))
        self.sender = (f'{self.get_fully_qualified_name()}@{socket.gethostname()}:'
                       f'{os.getpid()}')
        self._cmd = AccelCommand()
        self._cmd.header.frame_id = FRAME_ID
        self._cmd.vehicle_id = self.vehicle_id or 0
        self._cmd.sender = self.sender
        if self.entry:
            self.entering = Entering(self, self.entry, **vehicle)
        self.answered = 0
        self.failure: str | None = None
        self.pub = self.create_publisher(AccelCommand, topics.COMMANDS,
                                         qos.command_writer(run.v2v_reliability))
        # raw=True: the frame arrives serialized; the evaluator decodes it (once per host).
        # A pool's slots have none: the host reads the frame once and they answer from it.
        self.sub = (self.create_subscription(BeaconFrame, topics.BEACONS, self._on_frame,
                                             qos.beacon_reader(run.v2v_reliability),
                                             raw=True) if slot is None else None)

    def _on_frame(self, raw: bytes) -> None:
        if self.done.done():
            return
        t0 = time.thread_time() if self.prof is not None else 0.0
        try:
            msg = self.evaluator.decode(raw)
            if self.watch.heard(msg.step):
                self.watch.node.get_logger().info(f'joined the run at step {msg.step}')
            if self.vehicle_id is None:
                return                       # a CAV started by hand, not yet entered
            if self.entering is not None and self.vehicle_id not in frame_ids(msg):
                return                       # it has left: EntryExit says so, and it ends
        except Exception as err:  # noqa: BLE001 - callbacks must never raise (runtime.py)
            self._fail(failure(err))
            return
        self.answer(msg, self.vehicle_id, t0)

    def answer(self, msg: BeaconFrame, vehicle_id: int, t0: float = 0.0) -> None:
        """Publish the command of ``vehicle_id`` for frame ``msg`` (a pool's host calls it
        for each of its slots that drives a vehicle); ``t0``: when the frame's callback
        began (thread time, for the profile)."""
        if self.done.done():
            return
        if self.prof is not None and not t0:
            t0 = time.thread_time()
        try:
            answer = self.evaluator.command(msg, vehicle_id)
        except Exception as err:  # noqa: BLE001 - callbacks must never raise (runtime.py)
            self._fail(failure(err))
            return
        c = self._cmd
        c.header.stamp = msg.header.stamp
        c.step = msg.step
        c.vehicle_id = vehicle_id
        c.ax, c.ay = answer.ax, answer.ay
        c.filter_changed, c.unsafe_pairs = answer.changed, answer.unsafe_pairs
        t1 = time.thread_time() if self.prof is not None else 0.0
        try:
            self.pub.publish(c)
        except Exception as err:  # noqa: BLE001 - callbacks must never raise (runtime.py)
            if self.context.ok():     # else: shutting down (SIGINT/SIGTERM) meanwhile
                self._fail(f'cannot publish: {type(err).__name__}: {err}')
            return
        self.answered += 1
        if self.prof is not None:
            t2 = time.thread_time()
            self.prof.add('compute', t1 - t0)
            self.prof.add('publish', t2 - t1)
            self.prof.add('callbacks', t2 - t0)

    def _on_end(self, end: End) -> int | None:
        """The run's end: a failure for a CAV that asked to enter and never did."""
        why = (self.entering.on_end() if self.entering is not None
               and end.ending is not Ending.SIGNAL else None)
        if why is None:
            return None
        self.get_logger().error(why)
        return EXIT_FAILURE

    def _fail(self, why: str) -> None:
        self.failure = why
        self.get_logger().error(why)
        resolve(self.done, EXIT_FAILURE)


def _name_from_args(argv: list[str]) -> str:
    """cav_<id> from a ``-p vehicle_id:=N`` on the command line, cav_<entry>_<pid> from a
    ``-p entry:=NAME`` (a CAV started by hand on an open road), else 'cav'.

    Only picks the node's default name; the parameter itself is declared and validated by
    the node (a remap ``-r __node:=...`` still wins).
    """
    for i, a in enumerate(argv[:-1]):
        if a in ('-p', '--param') and argv[i + 1].startswith('vehicle_id:='):
            v = argv[i + 1].split(':=', 1)[1]
            if v.isdigit():
                return cav_name(int(v))
        if a in ('-p', '--param') and argv[i + 1].startswith('entry:='):
            v = argv[i + 1].split(':=', 1)[1]
            if v.isidentifier():
                return f'cav_{v}_{os.getpid()}'
    return 'cav'


def main(args: list[str] | None = None) -> int:
    argv = sys.argv if args is None else args
    return run_main('vehicle', lambda done: CavNode(_name_from_args(argv), done=done),
                    lambda node, signum: node.watch.signal(signum), argv)


if __name__ == '__main__':
    sys.exit(main())
