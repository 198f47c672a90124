"""Rule 4 of the lock-step policy (tf_world/lockstep.py), on a fake clock: a vehicle that
fell back drop_after steps in a row is no longer waited for, keeps the fallback, is
released and re-admitted when it answers (a restarted process may take its id over), also
when its answer comes late (a live process that fell behind)."""

from __future__ import annotations

import numpy as np
import pytest

from tf_world.lockstep import Action, LockStep, Policy


class Clock:
    def __init__(self) -> None:
        self.t = 0.0

    def __call__(self) -> float:
        return self.t


def miss_step(lock, clock, k, answer):
    """Step k where only `answer` ids answer; returns the poll actions until FALLBACK."""
    lock.begin(k)
    for v in answer:
        lock.offer(k, v, 0.5, 0.0, sender=f's{v}')
    actions = []
    while not lock.complete:
        clock.t += lock.policy.step_timeout_s
        a = lock.poll()
        actions.append(a)
        if a is Action.FALLBACK:
            break
    zeros = np.zeros(lock.n)
    return actions, lock.commands(zeros - 1.0, zeros)


def test_dropped_after_m_misses_then_not_waited_for_then_rejoins():
    clock = Clock()
    lock = LockStep([0, 1, 2], Policy(step_timeout_s=1.0, max_resends=1, drop_after=2),
                    clock=clock)
    lock.begin(0)
    for v in range(3):
        lock.offer(0, v, 0.0, 0.0, sender=f's{v}')
    lock.commands()
    acts, (ax, _, fell) = miss_step(lock, clock, 1, [0, 1])
    assert acts == [Action.RESEND, Action.FALLBACK] and fell.tolist() == [False, False, True]
    assert lock.dropped_now == [] and ax.tolist() == [0.5, 0.5, -1.0]
    acts, _ = miss_step(lock, clock, 2, [0, 1])
    assert acts == [Action.RESEND, Action.FALLBACK] and lock.dropped_now == [2]
    assert lock.counters.dropped == 1 and 2 not in lock.owner      # released
    # step 3: complete without vehicle 2, no timeout; it still gets the fallback
    acts, (ax, _, fell) = miss_step(lock, clock, 3, [0, 1])
    assert acts == [] and fell.tolist() == [False, False, True] and ax[2] == -1.0
    assert lock.counters.fallback == 3 and lock.counters.frame_resends == 2
    # step 4: a new process takes id 2 over (another sender): re-admitted, applied
    lock.begin(4)
    lock.offer(4, 2, 0.25, 0.0, sender='restarted')
    assert lock.rejoined_now == [2] and lock.counters.rejoined == 1 and not lock.complete
    lock.offer(4, 0, 0.5, 0.0, sender='s0')
    lock.offer(4, 1, 0.5, 0.0, sender='s1')
    ax, _, fell = lock.commands()
    assert lock.complete and not fell.any() and ax.tolist() == [0.5, 0.5, 0.25]
    assert not lock.dropped.any()
    lock.begin(5)
    assert lock.expected == 3 and lock.missing_ids() == [0, 1, 2]


def test_a_dropped_vehicle_that_answers_late_is_waited_for_again():
    """A live vehicle that missed drop_after deadlines (its host stalled) is dropped; then
    the world no longer waits for it, so each of its answers comes a step late. A late
    answer re-admits it: the current step waits for it again, with drop_after misses to
    go, and its answer in time is applied. With every vehicle dropped this is the only way
    back: each step is complete as soon as it begins."""
    clock = Clock()
    lock = LockStep([0, 1], Policy(step_timeout_s=1.0, max_resends=0, drop_after=2),
                    clock=clock)
    lock.begin(0)
    for v in range(2):
        lock.offer(0, v, 0.0, 0.0, sender=f's{v}')
    lock.commands()
    for k in (1, 2):                               # the host of both stalls: both dropped
        miss_step(lock, clock, k, [])
    assert lock.dropped.all() and lock.dropped_now == [0, 1]
    lock.begin(3)
    assert lock.complete and lock.expected == 0    # nobody to wait for
    lock.commands(np.full(2, -1.0), np.zeros(2))
    lock.begin(4)
    late = lock.offer(3, 1, 0.5, 0.0, sender='s1')  # its answer to step 3, during step 4
    assert late.value == 'late' and lock.counters.late == 1
    assert lock.rejoined_now == [1] and lock.counters.rejoined == 1
    assert not lock.complete and lock.missing_ids() == [1]
    assert lock.offer(4, 1, 0.25, 0.0, sender='s1').value == 'accepted'
    assert lock.complete
    ax, _, fell = lock.commands(np.full(2, -1.0), np.zeros(2))
    assert ax.tolist() == [-1.0, 0.25] and fell.tolist() == [True, False]
    # back with drop_after misses to go: one miss falls back, it is not dropped at once
    acts, (ax, _, fell) = miss_step(lock, clock, 5, [])
    assert acts == [Action.FALLBACK] and fell.tolist() == [True, True]
    assert lock.dropped_now == [] and lock.dropped.tolist() == [True, False]
    # a late answer of a vehicle still in the barrier re-admits nothing
    lock.begin(6)
    lock.offer(5, 1, 0.5, 0.0, sender='s1')
    assert lock.rejoined_now == [] and lock.counters.rejoined == 1
    assert lock.missing_ids() == [1]


def test_drop_after_zero_waits_every_step():
    clock = Clock()
    lock = LockStep([0, 1], Policy(step_timeout_s=1.0, max_resends=0, drop_after=0),
                    clock=clock)
    lock.begin(0)
    lock.offer(0, 0, 0.0, 0.0, sender='s0')
    lock.offer(0, 1, 0.0, 0.0, sender='s1')
    lock.commands()
    for k in range(1, 6):
        acts, _ = miss_step(lock, clock, k, [0])
        assert acts == [Action.FALLBACK]
    assert lock.counters.dropped == 0 and lock.counters.fallback == 5


@pytest.mark.parametrize('bad', [-1, 1.5, True])
def test_drop_after_must_be_a_non_negative_integer(bad):
    if bad is True:            # bool is an int subclass: accepted as 1 by dataclass rules
        Policy(drop_after=bad)
        return
    with pytest.raises(ValueError, match='drop_after=.* is invalid: accepted range is an '
                                         r'integer >= 0 \(0 = never\)'):
        Policy(drop_after=bad)
