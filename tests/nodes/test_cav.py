"""tf_vehicle.cav: a CAV computes exactly the batch engine's acceleration from a frame, and
the host's shared evaluation is bit-identical to each vehicle computing itself (no ROS
graph: messages are built in-process)."""

from __future__ import annotations

import numpy as np
import pytest

from tf_core.model.kernel import accelerations_fn
from tf_core.params import load_scenario
from tf_core.sim.engine import run
from tf_msgs.msg import BeaconFrame
from tf_vehicle.cav import CavError, SharedEvaluator, SoloEvaluator, frame_state
from tf_common.arrays import f64, u32


def frame(step, ids, x, y, vx, vy, length, width, vd, road=(1000.0, 10.2)) -> BeaconFrame:
    m = BeaconFrame()
    m.step = step
    m.road_length, m.road_width = road
    m.vehicle_id = u32(ids)
    m.x, m.y, m.vx, m.vy = f64(x), f64(y), f64(vx), f64(vy)
    m.length, m.width, m.desired_speed = f64(length), f64(width), f64(vd)
    return m


@pytest.fixture(scope='module')
def recorded():
    sc = load_scenario('nominal_nudging')
    from tf_core.sim.placement import initial_state
    n = 120
    s0 = initial_state(sc, n, 7)
    r = run(sc, n, 7, steps=60, record=True)
    return sc, s0, r.trajectory


def frames_of(s0, traj, steps):
    for k in steps:
        yield k, frame(k, s0.vehicle_id, traj['x'][k], traj['y'][k], traj['vx'][k],
                       traj['vy'][k], s0.length, s0.width, s0.desired_speed)


def test_frame_state_is_the_snapshot(recorded):
    sc, s0, traj = recorded
    _, m = next(frames_of(s0, traj, [3]))
    st = frame_state(m)
    assert st.vehicle_id.dtype == np.int64 and st.vehicle_id.tolist() == list(range(s0.n))
    assert np.array_equal(st.x, traj['x'][3]) and np.array_equal(st.width, s0.width)


def test_solo_and_shared_equal_the_batch_engine_bit_for_bit(recorded):
    sc, s0, traj = recorded
    solo = SoloEvaluator(sc)
    half = list(range(0, s0.n, 2))            # a host holding every other vehicle
    shared = SharedEvaluator(sc, half)
    evaluate = accelerations_fn(sc.strategy, sc.road, sc.measurement.time_step)
    changed = 0
    for k, m in frames_of(s0, traj, range(0, 60, 7)):
        cmd = evaluate(frame_state(m))        # every vehicle, as the batch engine's step
        for v in half:
            a = shared.command(m, v)
            b = solo.command(m, v)
            assert a == b == (traj['fx'][k][v], traj['fy'][k][v], bool(cmd.changed[v]),
                              int(cmd.unsafe_pairs[v])), (k, v)
            changed += a.changed
    assert shared.evaluations == len(range(0, 60, 7))
    assert changed > 0                        # the filter's flag is carried, not just False


def test_shared_evaluation_caches_per_frame(recorded):
    sc, s0, traj = recorded
    shared = SharedEvaluator(sc, [1, 2, 3])
    (_, m0), (_, m1) = frames_of(s0, traj, [10, 11])
    for v in (1, 2, 3):
        shared.command(m0, v)
    assert shared.evaluations == 1 and shared.hits == 2
    again = frame(10, s0.vehicle_id, traj['x'][10], traj['y'][10], traj['vx'][10],
                  traj['vy'][10], s0.length, s0.width, s0.desired_speed)   # a re-sent frame
    shared.command(again, 2)
    assert shared.evaluations == 1
    shared.command(m1, 2)
    assert shared.evaluations == 2


def test_unknown_own_id_is_a_clear_error(recorded):
    sc, s0, traj = recorded
    _, m = next(frames_of(s0, traj, [0]))
    with pytest.raises(CavError, match=r"vehicle_id=999 is not in the world's BeaconFrame of "
                                       r"step 0 \(120 vehicles, ids 0..119\)"):
        SoloEvaluator(sc).command(m, 999)
    with pytest.raises(CavError, match='vehicle_id=500'):
        SharedEvaluator(sc, [3, 500]).command(m, 3)


def test_other_road_and_malformed_frames_are_errors(recorded):
    sc, s0, traj = recorded
    wide = frame(0, s0.vehicle_id, traj['x'][0], traj['y'][0], traj['vx'][0],
                 traj['vy'][0], s0.length, s0.width, s0.desired_speed, road=(1000.0, 11.9))
    with pytest.raises(CavError, match='different scenarios'):
        SoloEvaluator(sc).command(wide, 1)
    short = frame(0, s0.vehicle_id, traj['x'][0][:-1], traj['y'][0], traj['vx'][0],
                  traj['vy'][0], s0.length, s0.width, s0.desired_speed)
    with pytest.raises(CavError, match='malformed BeaconFrame at step 0: x has 119 entries'):
        SoloEvaluator(sc).command(short, 1)


def test_a_cav_takes_the_frame_s_kinds_and_refuses_a_human_s_id():
    """In mixed traffic a CAV computes from the frame's kind and truck what the batch
    engine's MixedStrategy computes for it; a frame without them, a human's id, or kinds
    in an all-CAV run are clear errors."""
    from tf_common.arrays import u8
    from tf_core.model.kernel import HUMAN
    from tf_core.sim import humans
    from tf_core.sim.placement import initial_state
    sc = load_scenario('nominal_nudging', 'authors2019+passing',
                       traffic={'cav_share': 0.6, 'truck_share': 0.2})
    n, seed = 30, 3
    s0, kind, truck = humans.start(initial_state(sc, n, seed), sc, n, seed)
    m = frame(0, s0.vehicle_id, s0.x, s0.y, s0.vx, s0.vy, s0.length, s0.width,
              s0.desired_speed)
    m.kind, m.truck = u8(kind), u8(truck)
    cavs = np.flatnonzero(kind != HUMAN)
    batch = humans.MixedStrategy(sc, kind, truck, seed)(s0)
    shared = SharedEvaluator(sc, cavs.tolist())
    for v in cavs.tolist():
        got = shared.command(m, v)
        assert (got.ax, got.ay) == (batch.fx[v], batch.fy[v])
    human = int(np.flatnonzero(kind == HUMAN)[0])
    with pytest.raises(CavError, match=f'vehicle_id={human} is a human driver'):
        SoloEvaluator(sc).command(m, human)
    bare = frame(0, s0.vehicle_id, s0.x, s0.y, s0.vx, s0.vy, s0.length, s0.width,
                 s0.desired_speed)
    with pytest.raises(CavError, match='has no mixed traffic'):
        SoloEvaluator(sc).command(bare, int(cavs[0]))
    with pytest.raises(CavError, match='has mixed traffic'):
        SoloEvaluator(load_scenario('nominal_nudging', 'authors2019+passing')).command(
            m, int(cavs[0]))
