"""Executor and spin loop shared by the TrafficFluid nodes (chosen by measurement).

``rclpy.experimental.EventsExecutor`` is the default: with n vehicle nodes in one process it
was ~40x faster than ``SingleThreadedExecutor``, which rebuilds its wait set in Python on
every wait and takes one message per ready subscription (O(n^2) per step; ROS2-ON-PIP.md
and benchmarks/bench_ros2.py). ``executor:=single`` selects the stock one for comparison.

Two facts about EventsExecutor in the rclpy 7.1.6 wheels, measured here, shape the loop:

- ``executor.spin()`` (and ``rclpy.spin(node, executor)``) without a timeout never ran a
  callback (it busy-waited); ``spin_until_future_complete(done, timeout_sec=...)`` works,
  so :func:`spin_until_done` loops on it with a 1 s timeout.
- An exception raised inside a callback hung the process (busy loop, SIGTERM ignored), and
  so did ``rclpy.try_shutdown()`` called from a callback. Callbacks therefore never raise:
  a node that must stop records why and completes its ``done`` future; ``main`` then leaves
  the loop and exits with the status the future holds.
"""

from __future__ import annotations

import rclpy
from rclpy.context import Context
from rclpy.executors import Executor, SingleThreadedExecutor
from rclpy.task import Future

EXECUTORS = ('events', 'single')


def make_executor(kind: str = 'events', context: Context | None = None) -> Executor:
    """The executor ``kind`` ('events' or 'single') for ``context``."""
    if kind == 'events':
        from rclpy.experimental import EventsExecutor
        return EventsExecutor(context=context)
    if kind == 'single':
        return SingleThreadedExecutor(context=context)
    raise ValueError(f'executor={kind!r} is invalid: accepted are ' + ', '.join(EXECUTORS))


def spin_until_done(executor: Executor, done: Future, context: Context | None = None,
                    period_s: float = 1.0) -> None:
    """Spin until ``done`` completes or the context shuts down (SIGINT/SIGTERM).

    Raises ExternalShutdownException (or KeyboardInterrupt) on a signal, as rclpy.spin.
    """
    ctx = context if context is not None else rclpy.get_default_context()
    while ctx.ok() and not done.done():
        executor.spin_until_future_complete(done, timeout_sec=period_s)


def resolve(done: Future, status: int) -> None:
    """Complete ``done`` with an exit status unless it already holds one."""
    if not done.done():
        done.set_result(status)
