"""Executor and spin loop shared by the TrafficFluid nodes (chosen by measurement).

``rclpy.experimental.EventsExecutor`` is the default: with n vehicle nodes in one process it
was ~40x faster than ``SingleThreadedExecutor``, which rebuilds its wait set in Python on
every wait and takes one message per ready subscription (O(n^2) per step;
benchmarks/bench_ros2.py). ``executor:=single`` selects the stock one for comparison.

:func:`run_main` is the one Jazzy-pattern ``main`` every node executable calls.

Two measured facts about EventsExecutor in the rclpy 7.1.6 wheels shape the loop:

- ``executor.spin()`` (and ``rclpy.spin(node, executor)``) without a timeout never ran a
  callback (it busy-waited); ``spin_until_future_complete(done, timeout_sec=...)`` works,
  so :func:`spin_until_done` loops on it with a 1 s timeout.
- An exception raised inside a callback hung the process (busy loop, SIGTERM ignored), and
  so did ``rclpy.try_shutdown()`` called from a callback. Callbacks therefore never raise:
  a node that must stop records why and completes its ``done`` future; ``main`` then leaves
  the loop and exits with the status the future holds.

SIGINT and SIGTERM do not shut rclpy down (that would take the node's publishers with it):
they are handed to the node (``on_signal``), which ends its part of the run as
:mod:`tf_common.run_end` says (the world still tells everyone, the metrics node writes its
partial row) and completes ``done``. A node that has not done so ``SIGNAL_GRACE_S`` after
the signal, or gets a second one, exits at once with 128 + the signal's number.
"""

from __future__ import annotations

import signal
import sys
import time
from typing import Callable

import rclpy
from rclpy.context import Context
from rclpy.executors import Executor, ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions
from rclpy.task import Future

from .exit_guard import guard_exit
from .node_params import NodeParameterError, undeclared_overrides
from .qos import middleware_profile
from .status import EXIT_BAD_PARAMETER, EXIT_OK, exit_on_signal

EXECUTORS = ('events', 'single')
SIGNAL_GRACE_S = 5.0     # after a signal: the node's own end, or exit regardless


def make_executor(kind: str = 'events', context: Context | None = None) -> Executor:
    """The executor ``kind`` ('events' or 'single') for ``context``."""
    if kind == 'events':
        from rclpy.experimental import EventsExecutor
        return EventsExecutor(context=context)
    if kind == 'single':
        return SingleThreadedExecutor(context=context)
    raise ValueError(f'executor={kind!r} is invalid: accepted are ' + ', '.join(EXECUTORS))


def spin_until_done(executor: Executor, done: Future, context: Context | None = None,
                    period_s: float = 1.0,
                    give_up: Callable[[], bool] = lambda: False) -> None:
    """Spin until ``done`` completes, the context shuts down, or ``give_up()`` is true."""
    ctx = context if context is not None else rclpy.get_default_context()
    while ctx.ok() and not done.done() and not give_up():
        executor.spin_until_future_complete(done, timeout_sec=period_s)


def resolve(done: Future, status: int) -> None:
    """Complete ``done`` with an exit status unless it already holds one."""
    if not done.done():
        done.set_result(status)


def run_main(prog: str, make_node: Callable[[Future], Node],
             on_signal: Callable[[Node, int], None], args: list[str] | None = None,
             executor_kind: Callable[[Node], str] = lambda node: node.executor_kind,
             more_nodes: Callable[[Node], list[Node]] = lambda node: [],
             on_stop: Callable[[Node], None] | None = None) -> int:
    """The ``main`` of every TrafficFluid node, in the Jazzy shutdown pattern.

    The middleware profile (:func:`tf_common.qos.middleware_profile`); ``rclpy.init``
    without rclpy's signal handlers; build the node with ``make_node(done)`` (a
    NodeParameterError there is one line on stderr and exit 2, before anything spins);
    warn about parameter overrides the node does not declare (misspelt names would
    otherwise be ignored); spin until ``done`` completes (SIGINT and SIGTERM go to
    ``on_signal``, see the module docstring); then ``on_stop``, and ``destroy_node`` and
    ``rclpy.try_shutdown`` under :func:`tf_common.exit_guard.guard_exit` (the process ends
    in bounded time even if the middleware's teardown hangs). Returns the exit status
    ``done`` holds.

    Args:
        prog: the executable's name for error lines.
        make_node: builds the node from the ``done`` future.
        on_signal: SIGINT and SIGTERM call it with the node and the signal's number; it
            may only note the signal (it runs between bytecodes of whatever runs); the
            node then ends its part of the run and completes ``done``.
        args: command-line arguments for ``rclpy.init``.
        executor_kind: the executor the built node asks for ('events' or 'single').
        more_nodes: further nodes to spin in the same executor (a host's CAV nodes).
        on_stop: called before the node is destroyed.
    """
    middleware_profile()
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    done = Future()
    try:
        node = make_node(done)
        kind = executor_kind(node)
    except NodeParameterError as err:
        print(f'{prog}: {err}', file=sys.stderr)
        rclpy.try_shutdown()
        return EXIT_BAD_PARAMETER
    unknown, declared = undeclared_overrides(node)
    if unknown:
        node.get_logger().warning(
            f'ignored parameter override(s) {", ".join(unknown)}: not a parameter of '
            f'{prog}; accepted are ' + ', '.join(declared))
    signalled: list[tuple[int, float]] = []

    def handler(signum: int, _frame) -> None:
        signalled.append((signum, time.monotonic()))
        on_signal(node, signum)

    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, handler)

    def give_up() -> bool:
        return bool(signalled) and (len(signalled) > 1 or
                                    time.monotonic() - signalled[0][1] > SIGNAL_GRACE_S)

    executor = make_executor(kind)
    for each in (node, *more_nodes(node)):
        executor.add_node(each)
    try:
        spin_until_done(executor, done, give_up=give_up)
    except ExternalShutdownException:
        pass
    finally:
        if on_stop is not None:
            on_stop(node)
        status = exit_status(done, signalled)
        guard_exit(prog, status)
        node.destroy_node()
        rclpy.try_shutdown()
    if not done.done() and signalled:
        print(f'{prog}: no end of its own {SIGNAL_GRACE_S:g} s after '
              f'{signal.Signals(signalled[0][0]).name}: exiting', file=sys.stderr)
    return status


def exit_status(done: Future, signalled: list[tuple[int, float]]) -> int:
    """The exit status of a node's run: the one ``done`` holds; else 128 + the last signal
    (it got one and did not end by itself in time); else 0 (the context shut down)."""
    if done.done():
        return done.result()
    if signalled:
        return exit_on_signal(signalled[-1][0])
    return EXIT_OK
