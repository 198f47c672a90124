"""A vehicle host: many CAV nodes in one process (each its own rclpy Node).

The host node (``vehicle_host``, rename with ``-r __node:=...``) reads the process's
parameters and creates one :class:`tf_vehicle.vehicle_node.CavNode` per vehicle, named
``cav_<id>``, each with its own BeaconFrame subscription and AccelCommand publisher. The
CAV nodes ignore the process's command line (``use_global_arguments=False``) and get their
parameters from the host, so a remap of the host's name does not rename them. They are
lean (``enable_rosout=False, start_parameter_services=False``, ~0.4 MB each instead of
~1.4 MB), so 450 fit on 2 cores. All are spun by one EventsExecutor.

With ``shared_evaluation`` (default) the CAV nodes of the host share one vectorised
evaluation per frame (:class:`tf_vehicle.cav.SharedEvaluator`: bit-identical results, one
kernel call instead of one per vehicle); each node still answers from its own
callback with its own publisher. On an imperfect V2V radio they share one memory of what
the radio delivered to them (:class:`tf_vehicle.cav.AgedView`); without shared evaluation
each CAV keeps its own. With ``use_sim_time:=true`` one /clock subscription of
the host drives every CAV node's clock.

    ros2 run tf_vehicle vehicle_host --ros-args -p first_id:=0 -p count:=75
    ros2 run tf_vehicle vehicle_host --ros-args -p scenario:=motorway_onramp \
        -p family:=authors2019+passing -p pool:=200

Parameters (read-only; invalid values: one-line error, exit 2 before spinning):
    first_id (int), count (int): the vehicles first_id .. first_id + count - 1 [0, 0].
    vehicle_ids (int[]): an explicit list instead of first_id/count [[]].
    pool (int): an open road instead (docs/roads.md): this many CAV nodes
        ``<host>_slot_<j>`` made at the start, each taking a vehicle the world gives the
        host's pool when it enters and free again when it has left; when all are taken
        the pool grows by a quarter (the new nodes answer the current frame at once) [0:
        none].
    pool_index (int): the host's pool: its place in the world's ``required_hosts``; the
        world gives each entering vehicle a pool (the frame's ``pool``) [0].
    scenario, family, safety, v2v_reliability, v2v_range, v2v_loss, v2v_latency,
        v2v_loss_model, v2v_burst, v2v_hold, cav_share, truck_share, emergency: as the
        world's.
    vehicles (int), seed (int): mixed traffic (cav_share < 1): the world's n and seed, from
        which the host knows which of its ids are human drivers (tf_core.sim.kinds.kinds);
        it makes no node for those, the world drives them [0: required then, 1].
    frame_timeout_s (float): exit 1 after this long without a BeaconFrame [120.0].
    gone_after_s (float): exit 1 when the world, once alive, showed no liveliness this
        long [4.0].
    shared_evaluation (bool): one evaluation per frame for all of the host's CAVs [true].
    lean (bool): lean CAV nodes (no rosout, no parameter services) [true].
    executor (str): events | single [events].
    profile (bool): time the CAVs' compute and publish; logged at the end [false].
The host ends as :mod:`tf_common.run_end` says: 0 when the world says the run finished (a
RunEvent on the reliable events topic), 3 when the world was stopped, 130/143 on its own
SIGINT/SIGTERM, 1 when a CAV fails (e.g. its id is not in the world's frame), the world
fails the run or is gone, or no frame arrives for ``frame_timeout_s``. Its last line says
how many commands its CAVs sent.
"""

from __future__ import annotations

import sys
import time
from functools import partial

from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.task import Future
from rclpy.time_source import TimeSource
from tf_msgs.msg import BeaconFrame

from tf_core.params import ParameterError
from tf_core.sim import kinds

from tf_common import qos, topics
from tf_common.node_params import UINT32_MAX, NodeParameterError, accepted_after, declare, \
    declare_run, given_overrides, radio_text, scenario_of
from tf_common.profile import Profile
from tf_common.runtime import EXECUTORS, resolve, run_main
from tf_common.status import EXIT_FAILURE

from .cav import PoolEvaluator, SharedEvaluator, SoloEvaluator
from .vehicle_node import CavNode, cav_name, decode_frame, failure, vehicle_watch


def host_ids(first_id: int, count: int, vehicle_ids: list[int],
             count_given: bool = True) -> list[int]:
    """The host's vehicle ids from its parameters (``count_given``: the user set count);
    NodeParameterError if inconsistent or none."""
    if vehicle_ids:
        if count:
            raise NodeParameterError(f'count={count} is invalid: accepted range is 0 when '
                                     'vehicle_ids is given (they are exclusive)')
        bad = [v for v in vehicle_ids if not 0 <= v <= UINT32_MAX]
        if bad:
            raise NodeParameterError(f'vehicle_ids={vehicle_ids!r} is invalid: accepted '
                                     f'range is ids in [0, {UINT32_MAX}] ({bad[0]} is not)')
        if len(set(vehicle_ids)) != len(vehicle_ids):
            raise NodeParameterError(f'vehicle_ids={vehicle_ids!r} is invalid: accepted '
                                     'range is distinct ids')
        return sorted(vehicle_ids)
    if not count_given:
        raise NodeParameterError('no vehicles given: accepted are first_id and count (e.g. '
                                 '--ros-args -p first_id:=0 -p count:=75) or vehicle_ids '
                                 '(e.g. -p "vehicle_ids:=[3, 7]")')
    if not 1 <= count <= UINT32_MAX + 1 - first_id:
        raise NodeParameterError(f'count={count} is invalid: accepted range is an integer '
                                 f'in [1, {UINT32_MAX + 1 - first_id}] (or give vehicle_ids)')
    return list(range(first_id, first_id + count))


class VehicleHost(Node):
    """The host's parameter node; creates and owns the CAV nodes."""

    def __init__(self, done: Future | None = None, **node_kwargs) -> None:
        super().__init__('vehicle_host', **node_kwargs)
        self.done = done if done is not None else Future()
        p = partial(declare, self)
        first = p('first_id', 0, f'an integer in [0, {UINT32_MAX}]',
                  check=lambda v: 0 <= v <= UINT32_MAX)
        count = p('count', 0, 'an integer >= 1 (or 0 with vehicle_ids)',
                  check=lambda v: v >= 0)
        listed = p('vehicle_ids', [], 'a list of distinct integer ids', kind=list)
        pool = p('pool', 0, 'an integer >= 0 (0: the vehicles first_id/count or vehicle_ids)',
                 'Open roads: CAV nodes made at the start, each taking a vehicle as it '
                 'enters (the pool grows when they are all taken).', check=lambda v: v >= 0)
        pool_index = p('pool_index', 0, 'an integer in [0, 255]', 'Open roads: the pool '
                       "(this host's place in the world's required_hosts) whose vehicles "
                       'it drives.', check=lambda v: 0 <= v <= 255)
        run = declare_run(self)
        self.watch = vehicle_watch(self, self.done)
        shared = p('shared_evaluation', True, 'true or false')
        lean = p('lean', True, 'true or false')
        self.prof = Profile() if p('profile', False, 'true or false') else None
        self.executor_kind = p('executor', 'events', 'one of ' + ', '.join(EXECUTORS),
                               check=lambda v: v in EXECUTORS)
        n_world = p('vehicles', 0, 'an integer >= 0 (the world\'s; 0: not given)',
                    'Mixed traffic: the world\'s n, to know which ids are human drivers.',
                    check=lambda v: v >= 0)
        seed = p('seed', 1, 'an integer >= 0 (the world\'s)', 'Mixed traffic: the world\'s '
                 'seed, to know which ids are human drivers.', check=lambda v: v >= 0)
        sc, _, _ = scenario_of(run)
        warn = self.get_logger().warning
        self.run, self.lean, self.pool = run, lean, pool
        self.cavs: list[CavNode] = []
        t0 = time.monotonic()
        if pool:
            pool_params(given_overrides(self), sc, shared)
            self.ids = []
            self.evaluator = PoolEvaluator(sc, pool_index, pool, decode_frame, warn)
            self.cavs = [self._slot(j) for j in range(pool)]
        else:
            self.ids = host_ids(first, count, listed, 'count' in given_overrides(self))
            self.humans = 0
            if sc.traffic.cav_share < 1.0:
                self.ids, self.humans = cav_ids(self.ids, sc, n_world, seed)
            self.evaluator = (SharedEvaluator(sc, self.ids, decode_frame, warn) if shared
                              else None)
        for v in self.ids:
            self.cavs.append(CavNode(
                cav_name(v),
                evaluator=self.evaluator or SoloEvaluator(sc, decode_frame, warn),
                done=self.done, profile=self.prof, watch=self.watch, context=self.context,
                use_global_arguments=False, enable_rosout=not lean,
                start_parameter_services=not lean,
                parameter_overrides=[Parameter('vehicle_id', value=v)] + run.overrides()))
        # One /clock subscription (when use_sim_time) for all the CAV nodes' clocks.
        self.time_source = TimeSource(node=self)
        for cav in self.cavs:
            self.time_source.attach_clock(cav.get_clock())
        if pool:
            # ready: the kernel loaded, then the pool's one BeaconFrame reader, which the
            # world waits for (required_hosts) before step 0
            self.evaluator.warm_up()
            self.sub_frames = self.create_subscription(
                BeaconFrame, topics.BEACONS, self._on_pool_frame,
                qos.beacon_reader(run.v2v_reliability), raw=True)
        which = (f'pool {pool_index}' if pool
                 else f'ids {self.ids[0]}..{self.ids[-1]}' + (
                     f', {self.humans} human drivers among them skipped' if self.humans
                     else ''))
        self.get_logger().info(
            f'{len(self.cavs)} CAV nodes ({which}, {sc.name}, '
            f'{"shared" if shared else "per-vehicle"} evaluation, V2V {run.v2v_reliability}, '
            f'radio {radio_text(sc.radio, sc.strategy)}) in '
            f'{time.monotonic() - t0:.1f} s')

    def _slot(self, j: int) -> CavNode:
        """CAV node j of the pool (``<host>_slot_<j>``)."""
        return CavNode(f'{self.get_name()}_slot_{j:03d}', evaluator=self.evaluator, slot=j,
                       done=self.done, profile=self.prof, watch=self.watch,
                       context=self.context, use_global_arguments=False,
                       enable_rosout=not self.lean, start_parameter_services=not self.lean,
                       parameter_overrides=self.run.overrides())

    def _on_pool_frame(self, raw: bytes) -> None:
        """A frame: the pool takes and frees its vehicles (growing when all its slots are
        taken), evaluates them at once, and each slot that drives one answers."""
        if self.done.done():
            return
        t0 = time.thread_time() if self.prof is not None else 0.0
        ev = self.evaluator
        try:
            msg = ev.decode(raw)
            if self.watch.heard(msg.step):
                self.get_logger().info(f'joined the run at step {msg.step}')
            ev.update(msg)
            if ev.short:
                self._grow()
        except Exception as err:  # noqa: BLE001 - callbacks must never raise (runtime.py)
            self.get_logger().error(failure(err))
            resolve(self.done, EXIT_FAILURE)
            return
        for slot, vehicle_id in enumerate(ev.driving):
            if vehicle_id is not None:
                self.cavs[slot].answer(msg, vehicle_id, t0)
                t0 = 0.0

    def _grow(self) -> None:
        """More of the host's vehicles on the road than slots: a quarter more slots (at
        least the vehicles waiting). A new slot's writer is not yet matched by the world,
        so its first answer may be lost; the world's resend (step_timeout_s) then gets it."""
        ev = self.evaluator
        t0 = time.monotonic()
        new = [self._slot(j) for j in ev.grow(max(ev.short, len(ev.driving) // 4, 1))]
        for cav in new:
            self.time_source.attach_clock(cav.get_clock())
            self.executor.add_node(cav)
        self.cavs += new
        self.get_logger().warning(
            f'the pool grew to {len(ev.driving)} CAV nodes (all taken; '
            f'{time.monotonic() - t0:.2f} s); size it with the pool parameter')

    def destroy_node(self) -> None:
        for cav in self.cavs:
            cav.destroy_node()
        self.cavs = []
        super().destroy_node()


def cav_ids(ids: list[int], scenario, n: int, seed: int) -> tuple[list[int], int]:
    """(the CAVs among ``ids``, how many of them are human drivers) in the world's mixed
    traffic of n vehicles from ``seed``; NodeParameterError without n, for ids beyond it,
    or where no CAV is left."""
    if n == 0:
        raise NodeParameterError(f'vehicles=0 is invalid with cav_share='
                                 f'{scenario.traffic.cav_share:g}: accepted range is the '
                                 'world\'s n, to know which ids are human drivers')
    if ids[-1] >= n:
        raise NodeParameterError(f'vehicles={n} is invalid: accepted range is more than the '
                                 f'host\'s largest id ({ids[-1]})')
    try:
        cavs = sorted(set(ids) & set(kinds.cav_ids(scenario, n, seed)))
    except ParameterError as err:
        raise NodeParameterError(f'emergency={scenario.traffic.emergency} is invalid: '
                                 + accepted_after(err)) from None
    if not cavs:
        raise NodeParameterError(f'first_id/count is invalid: the ids {ids[0]}..{ids[-1]} '
                                 'are all human drivers (the world drives them): accepted are '
                                 'ids with a CAV among them')
    return cavs, len(ids) - len(cavs)


def pool_params(given: set[str], scenario, shared: bool) -> None:
    """NodeParameterError where a pool's parameters clash (a pool takes vehicles as they
    enter an open road; it has no ids of its own)."""
    bad = sorted(given & {'first_id', 'count', 'vehicle_ids'})
    if bad:
        raise NodeParameterError(f'{bad[0]} is invalid with pool: accepted is either a pool '
                                 '(an open road) or fixed vehicles (first_id/count, '
                                 'vehicle_ids)')
    if scenario.road.kind != 'open':
        raise NodeParameterError(f'pool is invalid on a ring (scenario={scenario.name!r}): '
                                 'accepted only on an open road, whose vehicles enter and '
                                 'leave (tf_core.params.road_names)')
    if not shared:
        raise NodeParameterError('shared_evaluation=false is invalid with pool: accepted '
                                 'is true (the pool evaluates its vehicles together)')


def _summary(host: VehicleHost) -> None:
    """Log what the host's CAVs sent (also after a signal)."""
    answered = sum(c.answered for c in host.cavs)
    ev = host.evaluator
    summary = f'{answered} commands sent' + (f', {ev.evaluations} shared evaluations'
                                             if ev is not None else '')
    if host.prof is not None:
        summary += '; profile ' + host.prof.as_json(node=host.get_name(),
                                                    vehicles=len(host.ids))
    host.get_logger().info(summary)


def main(args: list[str] | None = None) -> int:
    return run_main('vehicle_host', lambda done: VehicleHost(done=done),
                    lambda host, signum: host.watch.signal(signum), args,
                    more_nodes=lambda host: list(host.cavs), on_stop=_summary)


if __name__ == '__main__':
    sys.exit(main())
