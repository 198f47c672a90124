"""Fixtures of the in-process node tests: one rclpy Context per test, on its own domain.

ROS_DOMAIN_IDs 40-59 belong to these tests (the e2e tests use 20-39); each test gets the
next one, so that a straggler of one test never feeds the next.
"""

from __future__ import annotations

import itertools
import os
import time

import pytest

os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'

rclpy = pytest.importorskip('rclpy')
from rclpy.signals import SignalHandlerOptions  # noqa: E402

from tf_common.runtime import make_executor  # noqa: E402

_DOMAINS = itertools.cycle(range(40, 60))


class Harness:
    """Nodes of one test in one context, spun by one EventsExecutor.

    Callbacks of test helpers only record (an exception inside an EventsExecutor callback
    hangs the process: tf_common/runtime.py); assertions run outside, after spin_until.
    """

    def __init__(self, context) -> None:
        self.context = context
        self.executor = make_executor('events', context)
        self.nodes = []

    def add(self, *nodes):
        for node in nodes:
            self.nodes.append(node)
            self.executor.add_node(node)
        return nodes[0] if len(nodes) == 1 else nodes

    def spin_until(self, predicate, timeout_s: float = 20.0) -> bool:
        t_end = time.monotonic() + timeout_s
        while not predicate() and time.monotonic() < t_end:
            self.executor.spin_once(timeout_sec=0.05)
        return bool(predicate())

    def spin_for(self, seconds: float) -> None:
        t_end = time.monotonic() + seconds
        while time.monotonic() < t_end:
            self.executor.spin_once(timeout_sec=0.05)

    def close(self) -> None:
        for node in reversed(self.nodes):
            self.executor.remove_node(node)
            node.destroy_node()
        self.nodes = []


@pytest.fixture
def ros_context():
    """An initialised rclpy Context of its own (unique ROS_DOMAIN_ID, no signal handlers)."""
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=next(_DOMAINS),
               signal_handler_options=SignalHandlerOptions.NO)
    yield ctx
    rclpy.try_shutdown(context=ctx)


@pytest.fixture
def harness(ros_context):
    h = Harness(ros_context)
    yield h
    h.close()
