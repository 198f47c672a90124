"""A vehicle process is SIGKILLed mid-run: the world notices within its step timeout,
re-sends, falls back, then drops the dead vehicles from the barrier (lockstep.py rules 2-4),
counts every fallback, and the run completes with a result row; nothing hangs or is left
behind. The dead vehicles brake to a stop and stay, obstacles on the road: with passing
the ring flows around them, without it the survivors queue up behind them and stop."""

from __future__ import annotations

import csv
import os
import re
import signal
import time

import numpy as np
import pytest

from .conftest import barrier_params, log_ids, processes_of, wait_for

pytestmark = pytest.mark.e2e

K, N = 1200, 20
STEP_TIMEOUT_S, MAX_RESENDS, DROP_AFTER = 0.3, 1, 2


def test_killed_vehicle_host_falls_back_is_dropped_and_the_run_completes(launch):
    result = launch.log_dir.parent / 'result.csv'
    p = launch.start('--vehicles', str(N), '--processes', '2', '--steps', str(K),
                     '--result', str(result),
                     *barrier_params(STEP_TIMEOUT_S, MAX_RESENDS, DROP_AFTER))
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
    drops = log_ids(r'step (\d+): vehicle ids \[([0-9, ]+)\] fell back 2 steps in a row',
                    world)
    rejoins = log_ids(r'step (\d+): vehicle ids \[([0-9, ]+)\] answered again: back in '
                      r'the barrier', world)
    assert sorted(v for _, v in drops if v >= 10) == list(range(10, 20)), world
    assert all(step in (first + 1, first + 2) for step, v in drops if v >= 10), drops
    assert all(v < 10 for _, v in rejoins), rejoins            # the dead never answer
    # On a loaded machine the live host can miss deadlines too: its vehicles' fallbacks
    # are each logged (ids 0-9 in a fallback line) and counted on top. Where it missed
    # two in a row, its vehicles were dropped, and their next (late) answers re-admitted
    # them (rule 4): each such vehicle back, its fallbacks in between not logged.
    live = sum(sum(1 for v in ids.split(',') if int(v) < 10) for ids in re.findall(
        r'step \d+: no command from vehicle ids \[([0-9, ]+)\] after', world))
    for d, v in ((d, v) for d, v in drops if v < 10):
        back = [r for r, w in rejoins if w == v and r > d]
        assert back, f'live vehicle {v}, dropped at step {d}, never back in the barrier'
        live += back[0] - d - 1
    row = next(csv.DictReader(open(result)))
    # the 10 dead vehicles fall back in every step from `first` (some may have answered
    # step `first` before dying) to K - 1; the metrics node saw every step
    fb = int(row['fallback_commands'])
    assert 10 * (K - first - 1) < fb - live <= 10 * (K - first), (fb, live, first)
    assert int(row['frame_resends']) >= MAX_RESENDS
    assert row['gap_steps'] == '0' and row['complete'] == 'True'
    assert f'done: {K} steps' in world and f'dropped {len(drops)}' in world
    assert processes_of(launch.log_dir) == []
    print(f'fallback {t_fallback:.2f} s after the kill (declared {per_step:.2f} s + slack)')


# The ring of the passing test: 20 vehicles on the 1 km ring, host 1 (vehicles 10-19) killed
# at step ~300 of 1500. The batch engine, with those vehicles broken down at any step from
# 250 to 650 (every 10th), gives the survivors a mean speed of 12.8-33.5 m/s and a flow of
# 540-1200 veh/h over the last 300 steps with passing, 0 m/s and 0 veh/h without (seed 2;
# at 40-60 vehicles, half of them stopped boxes the survivors in for some of those steps).
RING_N, RING_K, RING_SEED, RING_WINDOW, KILL_AT = 20, 1500, 2, 300, 300


@pytest.mark.parametrize('family, flows', [('authors2019+passing', True),
                                           ('authors2019', False)])
def test_the_ring_flows_past_a_killed_hosts_vehicles_only_with_passing(launch, tmp_path,
                                                                         family, flows):
    result, npz = tmp_path / 'result.csv', tmp_path / 'traj.npz'
    p = launch.start('--vehicles', str(RING_N), '--processes', '2', '--steps', str(RING_K),
                     '--seed', str(RING_SEED), '--window', str(RING_WINDOW),
                     '--family', family, '--result', str(result), '--dump-npz', str(npz),
                     '--world-param', 'step_timeout_s:=0.5', '--world-param', 'max_resends:=1',
                     '--world-param', 'drop_after:=2', '--world-param', 'log_every:=20')
    assert wait_for(lambda: re.search(rf'step ({KILL_AT}|[3-9][0-9]{{2}})/',
                                      launch.log('world')), 120), launch.log('world')
    os.killpg(launch.node_pid('vehicle_host_1'), signal.SIGKILL)
    out, _ = p.communicate(timeout=240)
    assert p.returncode == 0, out
    world = launch.log('world')
    assert f'done: {RING_K} steps' in world and 'dropped 10' in world, world
    vx = np.load(npz)['vx']
    assert vx[-1, 10:].max() == 0.0                        # the dead ones: stopped, still
    survivors = float(vx[-RING_WINDOW:, :10].mean())       # m/s, over the window
    flow = float(next(csv.DictReader(open(result)))['flow_veh_h'])
    print(f'{family}: survivors {survivors:.2f} m/s, flow {flow:.0f} veh/h')
    if flows:
        assert survivors > 5.0 and flow > 0.0
    else:
        assert survivors < 0.1 and flow == 0.0
