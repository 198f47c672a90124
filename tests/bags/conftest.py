"""Fixtures of the bag tests: small batch runs written as bags, and ROS subprocess env."""

from __future__ import annotations

import itertools
import os
import sys
from pathlib import Path

import pytest

from tf_metrics import bag_io

HERE = Path(__file__).resolve().parent
PUBLISHER = HERE / 'world_publisher.py'
# The bag tests' own ROS_DOMAIN_IDs (the other tiers use other ranges): one per ROS test,
# so that a straggler can never feed the next test.
_DOMAINS = itertools.cycle(range(70, 80))

# A short run: 60 vehicles, 120 steps, window 40 (about 0.2 s in the batch engine).
SMALL = {'scenario_name': 'nominal_nudging', 'n': 60, 'seed': 4,
         'overrides': {'measurement': {'steps': 120, 'window': 40}}}


@pytest.fixture(scope='session')
def small_bag(tmp_path_factory):
    """(bag path, RunResult) of the SMALL run written with bag_io.write_batch_bag (MCAP)."""
    path = tmp_path_factory.mktemp('bags') / 'small'
    res = bag_io.write_batch_bag(path, **SMALL)
    return path, res


@pytest.fixture
def ros_env():
    """Environment for ROS subprocesses: a fresh domain of this area, localhost only."""
    env = dict(os.environ)
    env['ROS_DOMAIN_ID'] = str(next(_DOMAINS))
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    env['PYTHONUNBUFFERED'] = '1'
    return env


def recorder_cmd(bag: Path, *params: str) -> list[str]:
    """The recorder as a subprocess command line, with extra ``name:=value`` parameters."""
    cmd = [sys.executable, '-m', 'tf_metrics.recorder_node', '--ros-args',
           '-p', f'bag_path:={bag}', '-p', 'status_period_s:=0.0']
    for p in params:
        cmd += ['-p', p]
    return cmd


def publisher_cmd(*args: str) -> list[str]:
    return [sys.executable, str(PUBLISHER), *args]
