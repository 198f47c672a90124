"""tf_world.lockstep: the barrier's rules and its timeout policy (pure Python, no ROS)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from tf_core.params import Incident, load_scenario
from tf_core.sim import engine, incidents
from tf_core.sim.placement import initial_state
from tf_world.lockstep import Action, DuplicateVehicleError, LockStep, Policy, Verdict, \
    fallback_command


class FakeClock:
    def __init__(self) -> None:
        self.t = 100.0

    def __call__(self) -> float:
        return self.t


def make(ids=(0, 1, 2), **policy):
    clock = FakeClock()
    lock = LockStep(ids, Policy(**policy), clock=clock)
    return lock, clock


def test_complete_after_every_vehicle_and_commands_in_state_order():
    lock, _ = make(ids=(5, 7, 9))
    lock.begin(3)
    assert lock.offer(3, 9, 0.3, -0.3) is Verdict.ACCEPTED
    assert lock.offer(3, 5, 0.1, -0.1) is Verdict.ACCEPTED
    assert not lock.complete and lock.missing_ids() == [7]
    assert lock.offer(3, 7, 0.2, -0.2) is Verdict.ACCEPTED
    assert lock.complete
    ax, ay, fell = lock.commands()
    assert ax.tolist() == [0.1, 0.2, 0.3] and ay.tolist() == [-0.1, -0.2, -0.3]
    assert not fell.any() and lock.counters.rejected == 0


@pytest.mark.parametrize('step, vid, ax, ay, verdict, counter', [
    (4, 1, 0.5, 0.0, Verdict.WRONG_STEP, 'rejected_wrong_step'),
    (2, 1, 0.5, 0.0, Verdict.LATE, 'late'),
    (3, 99, 0.5, 0.0, Verdict.UNKNOWN_VEHICLE, 'rejected_unknown_vehicle'),
    (3, 1, math.nan, 0.0, Verdict.NON_FINITE, 'rejected_non_finite'),
    (3, 1, 0.0, math.inf, Verdict.NON_FINITE, 'rejected_non_finite'),
    (3, 1, -math.inf, 0.0, Verdict.NON_FINITE, 'rejected_non_finite'),
])
def test_bad_commands_are_counted_and_never_applied(step, vid, ax, ay, verdict, counter):
    lock, _ = make()
    lock.begin(3)
    assert lock.offer(step, vid, ax, ay, 's') is verdict
    assert getattr(lock.counters, counter) == 1
    assert lock.counters.rejected == (0 if counter == 'late' else 1)
    assert lock.received == 0 and not lock.got.any()
    assert lock.ax.tolist() == [0.0, 0.0, 0.0]


def test_duplicate_is_rejected_and_the_first_command_stays():
    lock, _ = make()
    lock.begin(1)
    lock.offer(1, 0, 1.0, 2.0, 's')
    assert lock.offer(1, 0, 9.0, 9.0, 's') is Verdict.DUPLICATE
    assert lock.counters.rejected_duplicate == 1 and lock.counters.rejected == 1
    assert lock.ax[0] == 1.0 and lock.ay[0] == 2.0 and lock.received == 1


def test_answers_to_a_re_sent_frame_are_counted_apart_not_rejected():
    """A healthy vehicle answers a re-sent frame again: its second answer, before or after
    the step was integrated, is the protocol (resend_answers), not a duplicate or late;
    a first answer after the step was given up is late."""
    lock, clock = make(step_timeout_s=1.0, max_resends=1)
    lock.begin(4)
    lock.offer(4, 0, 0.1, 0.0, 's')
    clock.t += 1.0
    assert lock.poll() is Action.RESEND
    assert lock.offer(4, 0, 0.1, 0.0, 's') is Verdict.RESEND_ANSWER    # before integration
    lock.offer(4, 1, 0.2, 0.0, 's')
    clock.t += 1.0
    assert lock.poll() is Action.FALLBACK                  # vehicle 2 never answered
    lock.commands(np.zeros(3), np.zeros(3))
    lock.begin(5)
    assert lock.offer(4, 1, 0.2, 0.0, 's') is Verdict.RESEND_ANSWER    # after integration
    assert lock.offer(4, 2, 0.3, 0.0, 's') is Verdict.LATE             # its first answer
    c = lock.counters
    assert (c.resend_answers, c.late, c.rejected_duplicate, c.rejected) == (2, 1, 0, 0)
    lock.offer(5, 0, 0.0, 0.0, 's')                        # no resend of step 5
    assert lock.offer(5, 0, 0.0, 0.0, 's') is Verdict.DUPLICATE


def test_a_second_sender_for_one_vehicle_id_is_an_error_naming_both():
    lock, _ = make()
    lock.begin(1)
    lock.offer(1, 2, 0.0, 0.0, '/cav_002@a:1')
    with pytest.raises(DuplicateVehicleError, match=r"vehicle id 2.*'/cav_002@a:1'.*"
                                                    r"'/cav_002@b:7'"):
        lock.offer(1, 2, 0.0, 0.0, '/cav_002@b:7')
    # a late or bad command from another sender is detected too
    with pytest.raises(DuplicateVehicleError):
        lock.offer(0, 2, math.nan, 0.0, 'other')


def test_timeout_resends_then_falls_back():
    lock, clock = make(step_timeout_s=1.0, max_resends=2)
    lock.begin(5)
    lock.offer(5, 0, 0.5, 0.5)
    clock.t += 0.9
    assert lock.poll() is Action.WAIT
    clock.t += 0.2
    assert lock.poll() is Action.RESEND and lock.counters.frame_resends == 1
    assert lock.poll() is Action.WAIT            # the timeout restarts at a resend
    clock.t += 1.0
    assert lock.poll() is Action.RESEND and lock.counters.frame_resends == 2
    clock.t += 1.0
    assert lock.poll() is Action.FALLBACK
    fbx, fby = np.array([-1.0, -2.0, -3.0]), np.array([0.1, 0.2, 0.3])
    ax, ay, fell = lock.commands(fbx, fby)
    assert ax.tolist() == [0.5, -2.0, -3.0] and ay.tolist() == [0.5, 0.2, 0.3]
    assert fell.tolist() == [False, True, True] and lock.counters.fallback == 2
    lock.begin(6)
    assert lock.resends == 0 and lock.missing_ids() == [0, 1, 2]


def test_complete_step_never_times_out():
    lock, clock = make(step_timeout_s=1.0)
    lock.begin(2)
    for v in (0, 1, 2):
        lock.offer(2, v, 0.0, 0.0)
    clock.t += 100
    assert lock.poll() is Action.WAIT


def test_missing_commands_need_a_fallback():
    lock, _ = make()
    lock.begin(1)
    with pytest.raises(ValueError, match='3 command'):
        lock.commands()


def test_startup_repeats_uncounted_then_fails():
    lock, clock = make(startup_repeat_s=1.0, startup_timeout_s=5.0)
    lock.begin(0)
    lock.offer(0, 0, 0.0, 0.0, 's0')
    clock.t += 1.0
    assert lock.poll() is Action.RESEND
    assert lock.counters.frame_resends == 0
    # vehicle 0 answers the repeat: not a rejection
    assert lock.offer(0, 0, 0.0, 0.0, 's0') is Verdict.DUPLICATE
    assert lock.counters.rejected == 0 and lock.counters.startup_repeats == 1
    clock.t += 4.0
    assert lock.poll() is Action.FAIL
    assert lock.missing_ids() == [1, 2]


def test_answers_to_startup_repeats_after_step_0_are_not_late():
    lock, _ = make()
    lock.begin(0)
    for v in (0, 1, 2):
        lock.offer(0, v, 0.0, 0.0, f's{v}')
    lock.begin(1)
    assert lock.offer(0, 1, 0.0, 0.0, 's1') is Verdict.LATE
    assert lock.counters.late == 0 and lock.counters.startup_repeats == 1
    lock.begin(2)
    assert lock.offer(1, 1, 0.0, 0.0, 's1') is Verdict.LATE
    assert lock.counters.late == 1


def test_fallback_commands():
    vx, vy = np.array([0.0, 0.5, 20.0]), np.array([0.0, 1.0, -2.0])
    ax, ay = fallback_command('brake', vx, vy, 0.2, -4.5, 1.5)
    assert ax.tolist() == [0.0, -2.5, -4.5]
    assert ay.tolist() == [0.0, -1.5, 1.5]
    assert vx[1] + ax[1] * 0.2 == 0.0                       # never reverses
    ax, ay = fallback_command('coast', vx, vy, 0.2, -4.5, 1.5)
    assert not ax.any() and not ay.any()


def test_the_brake_fallback_is_a_broken_down_vehicles_command():
    """A vehicle the world falls back for gets, bit for bit, what the batch engine gives a
    broken-down one (tf_core.sim.incidents.override: the backup command): it stops and
    stays, an obstacle for the others, not a hole."""
    sc = load_scenario('nominal_nudging', 'authors2019', incidents=[Incident(0, (1, 4))])
    state = initial_state(sc, 8, 1)
    rng = np.random.default_rng(3)
    state = dataclasses.replace(state, vx=rng.uniform(0, 35, 8), vy=rng.uniform(-2, 2, 8))
    mask = incidents.stopped(sc, 8, state.vehicle_id, 0)
    nominal = engine.applied(rng.normal(size=8), rng.normal(size=8))
    backup = incidents.override(nominal, state, mask, sc)
    s = sc.strategy
    ax, ay = fallback_command('brake', state.vx, state.vy, sc.measurement.time_step,
                              s.ux_min, s.uy_max)
    assert ax[mask].tobytes() == backup.fx[mask].tobytes()
    assert ay[mask].tobytes() == backup.fy[mask].tobytes()


def test_a_replaced_command_counts_its_unsafe_pairs_not_its_filter_change():
    """The filter counts of the applied commands, as the batch engine's: a broken-down
    vehicle's command is replaced, so its filter's change is not counted; the unsafe pairs
    it found are (they are of the true state)."""
    lock, _ = make()
    lock.begin(1)
    for v in range(3):
        lock.offer(1, v, 0.0, 0.0, f's{v}', changed=True, unsafe_pairs=1)
    lock.commands(replaced=np.array([False, True, False]))
    assert (lock.counters.filter_changed, lock.counters.unsafe_pairs) == (2, 3)


@pytest.mark.parametrize('kw, match', [
    ({'step_timeout_s': 0.0}, 'step_timeout_s=0.0 is invalid'),
    ({'max_resends': -1}, 'max_resends=-1 is invalid'),
    ({'fallback': 'stop'}, "fallback='stop' is invalid: accepted are brake, coast"),
])
def test_policy_validation(kw, match):
    with pytest.raises(ValueError, match=match):
        Policy(**kw)


def test_duplicate_ids_refused():
    with pytest.raises(ValueError, match='duplicate'):
        LockStep([1, 1])


def test_changing_vehicles_keep_their_barrier_state_and_departed_ones_are_late():
    """An open road: between steps some vehicles leave and some enter. One that stays keeps
    its misses and sender; one that entered is awaited; one that left is never waited for,
    its late command is counted late (not an unknown vehicle) and its id is released."""
    lock, clock = make(ids=(3, 4, 5), step_timeout_s=1.0, max_resends=0, drop_after=2)
    lock.begin(1)
    for v in (3, 5):
        lock.offer(1, v, 0.1 * v, 0.0, f's{v}')
    clock.t += 1.0
    assert lock.poll() is Action.FALLBACK
    lock.commands(np.full(3, -1.0), np.zeros(3))
    assert lock.misses.tolist() == [0, 1, 0]
    lock.change_vehicles([4, 5, 6])              # 3 left, 6 entered
    assert lock.ids.tolist() == [4, 5, 6] and lock.misses.tolist() == [1, 0, 0]
    lock.begin(2)
    assert lock.expected == 3
    assert lock.offer(1, 3, 0.0, 0.0, 's3') is Verdict.LATE
    assert lock.counters.late == 1 and lock.counters.rejected_unknown_vehicle == 0
    with pytest.raises(DuplicateVehicleError):
        lock.offer(2, 5, 0.0, 0.0, 'another')    # 5 stayed: its sender too
    assert lock.offer(2, 6, 0.6, 0.0, 's6') is Verdict.ACCEPTED
    assert lock.offer(2, 5, 0.5, 0.0, 's5') is Verdict.ACCEPTED
    assert lock.missing_ids() == [4]
    clock.t += 1.0
    assert lock.poll() is Action.FALLBACK
    ax, _, fell = lock.commands(np.full(3, -2.0), np.zeros(3))
    assert ax.tolist() == [-2.0, 0.5, 0.6] and fell.tolist() == [True, False, False]
    assert lock.dropped_now == [4]                 # its second miss in a row
    lock.change_vehicles([5, 6])                  # 4 left while dropped
    lock.begin(3)
    assert lock.expected == 2 and not lock.dropped.any()
    assert lock.offer(3, 3, 0.0, 0.0, 'a new node') is Verdict.UNKNOWN_VEHICLE


def test_an_empty_road_is_complete():
    lock, _ = make(ids=())
    lock.begin(0)
    assert lock.complete and lock.poll() is Action.WAIT
    ax, ay, fell = lock.commands()
    assert ax.size == ay.size == fell.size == 0
