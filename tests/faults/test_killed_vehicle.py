"""A vehicle process is SIGKILLed mid-run: the world notices within its step timeout,
re-sends, falls back, then drops the dead vehicles from the barrier (lockstep.py rules 2-4),
counts every fallback, and the run completes with a result row; nothing hangs or is left
behind."""

from __future__ import annotations

import csv
import os
import re
import signal
import time

import pytest

from .conftest import processes_of, wait_for

pytestmark = pytest.mark.e2e

K, N = 1200, 20
STEP_TIMEOUT_S, MAX_RESENDS, DROP_AFTER = 0.3, 1, 2


def test_killed_vehicle_host_falls_back_is_dropped_and_the_run_completes(launch):
    result = launch.log_dir.parent / 'result.csv'
    p = launch.start('--vehicles', str(N), '--processes', '2', '--steps', str(K),
                     '--result', str(result),
                     '--world-param', f'step_timeout_s:={STEP_TIMEOUT_S}',
                     '--world-param', f'max_resends:={MAX_RESENDS}',
                     '--world-param', f'drop_after:={DROP_AFTER}',
                     '--world-param', 'log_every:=20')
    assert wait_for(lambda: re.search(r'step (1[0-9]{2}|[2-9][0-9]{2})/', launch.log('world')),
                    90), launch.log('world')
    victim = launch.node_pid('vehicle_host_1')
    assert victim is not None
    os.killpg(victim, signal.SIGKILL)
    t_kill = time.monotonic()
    per_step = (MAX_RESENDS + 1) * STEP_TIMEOUT_S        # the declared detection time
    assert wait_for(lambda: 'no command from vehicle ids' in launch.log('world'), per_step + 5)
    t_fallback = time.monotonic() - t_kill
    assert wait_for(lambda: 'dropped from the barrier' in launch.log('world'),
                    DROP_AFTER * per_step + 5)
    out, _ = p.communicate(timeout=120)
    assert p.returncode == 0, out
    assert out.strip().splitlines()[-1].startswith('flow_veh_h=')
    assert 'vehicles_1 was killed (status 137)' in out
    world = launch.log('world')
    first = int(re.search(r'step (\d+): no command from vehicle ids \[([0-9, ]+)\]', world)[1])
    # The host may die half-way through answering step `first`: the vehicles it answered
    # for fall back from the next step on, and are dropped one step later.
    drops = re.findall(r'step (\d+): vehicle ids \[([0-9, ]+)\] fell back 2 steps in a row',
                       world)
    dropped = sorted(int(v) for _, ids in drops for v in ids.split(','))
    assert dropped == list(range(10, 20)), world
    assert all(int(step) in (first + 1, first + 2) for step, _ in drops), drops
    row = next(csv.DictReader(open(result)))
    # the 10 dead vehicles fall back in every step from `first` (some may have answered
    # step `first` before dying) to K - 1; the metrics node saw every step. On a loaded
    # machine the live host can miss a step's deadline too: its vehicles' fallbacks are
    # each logged (ids 0-9 in a fallback line) and counted on top.
    live = sum(sum(1 for v in ids.split(',') if int(v) < 10) for ids in re.findall(
        r'step \d+: no command from vehicle ids \[([0-9, ]+)\] after', world))
    fb = int(row['fallback_commands'])
    assert 10 * (K - first - 1) < fb - live <= 10 * (K - first), (fb, live, first)
    assert int(row['frame_resends']) >= MAX_RESENDS
    assert row['gap_steps'] == '0' and row['complete'] == 'True'
    assert f'done: {K} steps' in world and f'dropped 10' in world
    assert processes_of(launch.log_dir) == []
    print(f'fallback {t_fallback:.2f} s after the kill (declared {per_step:.2f} s + slack)')
