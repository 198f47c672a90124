"""tf_common.run_end: every way a run ends, as a node other than the world sees it (pure
Python, fake clock)."""

from __future__ import annotations

import re
import signal
from pathlib import Path

import pytest

from tf_common.run_end import Ending, Liveliness, RunEnd, event_end
from tf_common.status import EVENT_FAILED, EVENT_FINISHED, EVENT_STOPPED, EXIT_FAILURE, \
    EXIT_OK, EXIT_RUN_FAILED, EXIT_STOPPED


class FakeClock:
    def __init__(self) -> None:
        self.t = 50.0

    def __call__(self) -> float:
        return self.t


def make(**kw):
    clock = FakeClock()
    return RunEnd(clock=clock, **kw), clock


@pytest.mark.parametrize('event, ending, status, words', [
    (EVENT_FINISHED, Ending.FINISHED, EXIT_OK, 'the run finished at step 40'),
    (EVENT_FAILED, Ending.FAILED, EXIT_RUN_FAILED, 'the world failed the run at step 40: why'),
    (EVENT_STOPPED, Ending.STOPPED, EXIT_STOPPED, 'the world stopped the run at step 40 (why)'),
])
def test_each_event_of_the_world_is_an_end_with_its_status(event, ending, status, words):
    end, _ = make()
    assert end.poll() is None
    end.event(event, 40, 'why')
    got = end.poll()
    assert got.ending is ending and got.status == status and words in got.line


def test_an_unknown_event_is_no_end():
    assert event_end(99, 3, '') is None
    end, _ = make()
    end.event(99, 3)
    assert end.poll() is None


@pytest.mark.parametrize('sig, status', [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_a_signal_ends_at_once_with_128_plus_its_number(sig, status):
    end, _ = make(drain_s=5.0)
    end.heard(7)
    end.signal(sig)
    got = end.poll()                       # no drain for the node's own signal
    assert got.ending is Ending.SIGNAL and got.status == status
    assert got.line == f'stopped by {sig.name} at step 7: exiting'


def test_the_first_end_wins():
    end, clock = make(gone_after_s=1.0)
    end.liveliness(1)
    end.event(EVENT_STOPPED, 9, 'world stopped by SIGINT')
    end.liveliness(0)
    clock.t += 10
    end.signal(signal.SIGTERM)
    end.event(EVENT_FINISHED, 10)
    assert end.poll().ending is Ending.STOPPED


def test_the_world_is_gone_after_gone_after_s_without_liveliness():
    end, clock = make(gone_after_s=4.0)
    end.liveliness(1)
    end.heard(0)
    end.heard(120)
    end.liveliness(0)                      # SIGKILL: the lease ran out
    clock.t += 3.9
    assert end.poll() is None              # a short partition passes
    clock.t += 0.1
    got = end.poll()
    assert got.ending is Ending.WORLD_GONE and got.status == EXIT_FAILURE
    assert 'no liveliness for 4.0 s' in got.line and 'after step 120' in got.line


def test_liveliness_back_within_gone_after_s_changes_nothing():
    end, clock = make(gone_after_s=4.0)
    end.liveliness(1)
    for _ in range(5):                     # cut off 3 s, five times
        end.liveliness(0)
        clock.t += 3.0
        assert end.poll() is None
        end.liveliness(1)
        clock.t += 100.0                   # alive: time does not count
        assert end.poll() is None


def test_a_world_never_seen_is_never_gone():
    end, clock = make(gone_after_s=1.0)
    end.liveliness(0)
    clock.t += 1000
    assert end.poll() is None              # started before the world: silence_s decides


def test_silence_since_the_start_then_since_the_last_step():
    end, clock = make(silence_s=2.0, heard_what='BeaconFrame', silence_param='frame_timeout_s')
    clock.t += 1.9
    assert end.poll() is None
    clock.t += 0.1
    got = end.poll()
    assert got.ending is Ending.SILENT and got.status == EXIT_FAILURE
    assert got.line.startswith('no BeaconFrame for 2 s since the node started '
                               '(frame_timeout_s): is the world running')
    end, clock = make(silence_s=2.0, heard_what='BeaconFrame')
    assert end.heard(5) is True and end.heard(6) is False      # joined at 5
    clock.t += 2.0
    assert 'since the last one (the run joined at step 5)' in end.poll().line


def test_an_end_of_the_world_waits_for_the_backlog_to_drain():
    end, clock = make(drain_s=0.5)
    end.heard(100)
    end.event(EVENT_STOPPED, 300, 'world stopped by SIGTERM')
    for k in range(101, 301):              # the queued WorldStates keep coming
        clock.t += 0.01
        end.heard(k)
        assert end.poll() is None
    clock.t += 0.5
    assert end.poll().ending is Ending.STOPPED


def test_liveliness_counts_and_validation():
    clock = FakeClock()
    live = Liveliness(2.0, clock)
    assert not live.seen and not live.gone()
    live.changed(2)
    live.changed(1)                        # one of two writers left: still alive
    clock.t += 10
    assert live.alive and live.silent_s() == 0.0 and not live.gone()
    live.changed(0)
    clock.t += 2.0
    assert live.gone() and live.silent_s() == 2.0
    with pytest.raises(ValueError, match='gone_after_s=0 is invalid'):
        Liveliness(0, clock)


def test_the_launch_script_reads_a_followed_failure_by_the_same_status():
    """scripts/launch_ring.sh tells a node that ended with the world's failure from one that
    failed by itself by EXIT_RUN_FAILED, which it spells out as a shell constant."""
    script = (Path(__file__).resolve().parents[2] / 'scripts' / 'launch_ring.sh').read_text()
    spelled = re.findall(r'^EXIT_RUN_FAILED=(\d+)\b', script, flags=re.M)
    assert spelled == [str(EXIT_RUN_FAILED)]
