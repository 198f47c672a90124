"""The end of a run as every node sees it: one protocol for every way a run ends. Pure
Python (no ROS), clock injectable, so every rule is unit-testable; the nodes adapt it
(:mod:`tf_common.run_watch`, the world node).

How a run ends, and the exit status of each node:

=========================================  ===============================  =================
the end                                    the world                        every other node
=========================================  ===============================  =================
finished: step K integrated                RunEvent FINISHED, 0             0 on the event
failed: duplicate ids, startup timeout,    RunEvent FAILED (reason), 1      4 on the event
  internal error, the metrics node gone
the world stopped by SIGINT/SIGTERM        RunEvent STOPPED, 130 / 143      3 on the event
the world gone: crashed, SIGKILLed, cut    -                                1 after
  off from this node                                                        ``gone_after_s``
this node stopped by SIGINT/SIGTERM        (the row above)                  130 / 143
=========================================  ===============================  =================

The world's RunEvent writer and the metrics node's Metrics writer assert DDS liveliness
(automatic, :data:`tf_common.qos.LIVELINESS_LEASE_S`): the middleware's own threads, not
Python, so a busy node stays alive and a dead one (SIGKILL, a crash) loses it within the
lease. A peer that was alive and has shown no liveliness for ``gone_after_s`` is gone
(:class:`Liveliness`): long enough for a short network partition or a starved host to
pass, short enough that every node learns the end within ``LIVELINESS_LEASE_S +
gone_after_s`` plus one watch period. The first end a node learns is its end
(:class:`RunEnd`); a later one changes nothing. The metrics node writes its partial row
whatever the end. A vehicle host gone is not an end: the world's lock-step policy covers
its vehicles (tf_world/lockstep.py, rules 2-4) and the run goes on.

Status 4 (:data:`tf_common.status.EXIT_RUN_FAILED`), not 1, for a node that ended on the
world's FAILED: whoever watches the processes (scripts/launch_ring.sh, the launch files)
can then tell a node that failed by itself (1) from one that followed the world, and
report the world's failure whichever process exits first.
"""

from __future__ import annotations

import enum
import signal
import time
from dataclasses import dataclass
from typing import Callable

from .status import EVENT_FAILED, EVENT_FINISHED, EVENT_STOPPED, EXIT_FAILURE, EXIT_OK, \
    EXIT_RUN_FAILED, EXIT_STOPPED, exit_on_signal

# How long a peer that was alive may show no liveliness before it is gone (s).
GONE_AFTER_S = 4.0


class Ending(enum.Enum):
    """Why a node's part of the run ended."""

    FINISHED = 'finished'        # the world integrated step K
    FAILED = 'failed'            # the world failed the run (the reason says why)
    STOPPED = 'stopped'          # the world was stopped by a signal
    WORLD_GONE = 'world_gone'    # the world lost its liveliness for gone_after_s
    SILENT = 'silent'            # nothing heard from the world for silence_s
    SIGNAL = 'signal'            # this node was stopped by a signal


@dataclass(frozen=True)
class End:
    """A node's end: why, its exit status, and the line it logs."""

    ending: Ending
    status: int
    line: str


def signal_name(signum: int) -> str:
    """'SIGINT' for 2."""
    try:
        return signal.Signals(signum).name
    except ValueError:
        return f'signal {signum}'


def signal_end(signum: int, step: int | None) -> End:
    """This node got SIGINT/SIGTERM (at ``step``, None before it saw one)."""
    where = 'before the run started' if step is None else f'at step {step}'
    return End(Ending.SIGNAL, exit_on_signal(signum),
               f'stopped by {signal_name(signum)} {where}: exiting')


def event_end(event: int, step: int, reason: str) -> End | None:
    """The end a RunEvent of the world announces (None: not an end)."""
    if event == EVENT_FINISHED:
        return End(Ending.FINISHED, EXIT_OK, f'the run finished at step {step}: exiting')
    if event == EVENT_FAILED:
        return End(Ending.FAILED, EXIT_RUN_FAILED,
                   f'the world failed the run at step {step}: {reason}')
    if event == EVENT_STOPPED:
        return End(Ending.STOPPED, EXIT_STOPPED,
                   f'the world stopped the run at step {step} ({reason}): exiting')
    return None


class Liveliness:
    """A peer's DDS liveliness over time: alive-count changes in, 'gone since' out.

    Args:
        gone_after_s: how long a peer that was alive may show none before it is gone.
        clock: monotonic time source in seconds (injectable for tests).
    """

    def __init__(self, gone_after_s: float = GONE_AFTER_S,
                 clock: Callable[[], float] = time.monotonic) -> None:
        if not gone_after_s > 0:
            raise ValueError(f'gone_after_s={gone_after_s!r} is invalid: accepted range '
                             'is > 0 s')
        self.gone_after_s = gone_after_s
        self.clock = clock
        self.alive = False
        self.seen = False        # alive at least once
        self.lost_at = clock()   # when the alive count last fell to 0

    def changed(self, alive_count: int) -> None:
        """The number of the peer's live writers changed to ``alive_count``."""
        alive = alive_count > 0
        if alive:
            self.seen = True
        elif self.alive:
            self.lost_at = self.clock()
        self.alive = alive

    def silent_s(self) -> float:
        """Seconds since the peer lost its liveliness (0 while it is alive)."""
        return 0.0 if self.alive else self.clock() - self.lost_at

    def gone(self) -> bool:
        """True once a peer that was alive has shown no liveliness for gone_after_s."""
        return self.seen and not self.alive and self.silent_s() >= self.gone_after_s


class RunEnd:
    """What ends the part of a node other than the world in a run.

    Inputs: the world's RunEvents (:meth:`event`), the liveliness of its RunEvent writer
    (:meth:`liveliness`), the steps heard of (:meth:`heard`: frames, WorldStates), a signal
    (:meth:`signal`) and time. :meth:`poll` gives the node's :class:`End` once one applies,
    and the same one ever after: the first end wins.

    Args:
        gone_after_s: the world, once alive, may show no liveliness this long.
        silence_s: None, or the longest time with nothing heard (since the start, then
            since the last step heard) before the node gives up (a vehicle's
            ``frame_timeout_s``: no world, or one it cannot hear).
        heard_what: what :meth:`heard` reports, for the silence line ('BeaconFrame').
        silence_param: the name of silence_s in the node's parameters, for that line.
        drain_s: an end the world announces takes effect once nothing was heard for this
            long: a reader with a backlog (the metrics node) first takes what the world
            sent before it. A signal to the node takes effect at once.
        clock: monotonic time source in seconds (injectable for tests).
    """

    def __init__(self, gone_after_s: float = GONE_AFTER_S, silence_s: float | None = None,
                 heard_what: str = 'message', silence_param: str = 'silence_s',
                 drain_s: float = 0.0,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self.world = Liveliness(gone_after_s, clock)
        self.silence_s = silence_s
        self.heard_what = heard_what
        self.silence_param = silence_param
        self.drain_s = drain_s
        self.clock = clock
        self.step: int | None = None      # the last step heard of
        self.joined: int | None = None    # the first step heard of
        self.last_heard = clock()
        self.end: End | None = None

    def _decide(self, end: End | None) -> None:
        if self.end is None:
            self.end = end

    def heard(self, step: int | None = None) -> bool:
        """A message of ``step`` (None: of no step) arrived; True for the first message of
        a step (the node joined)."""
        self.last_heard = self.clock()
        if step is None:
            return False
        self.step = int(step)
        if self.joined is None:
            self.joined = self.step
            return True
        return False

    def event(self, event: int, step: int, reason: str = '') -> None:
        """A RunEvent of the world."""
        self._decide(event_end(event, step, reason))

    def liveliness(self, alive_count: int) -> None:
        """The alive count of the world's RunEvent writers changed."""
        self.world.changed(alive_count)

    def signal(self, signum: int) -> None:
        """This node got SIGINT or SIGTERM."""
        self._decide(signal_end(signum, self.step))

    def poll(self) -> End | None:
        """The node's end, once one applies (and its drain is over); else None."""
        if self.end is None:
            self._decide(self._timed_out())
        if self.end is None:
            return None
        if (self.end.ending is not Ending.SIGNAL
                and self.clock() - self.last_heard < self.drain_s):
            return None                  # the world's end: take its backlog in first
        return self.end

    def _timed_out(self) -> End | None:
        """The end that time brings: the world gone, or silent for silence_s."""
        where = 'before any step' if self.step is None else f'after step {self.step}'
        if self.world.gone():
            return End(Ending.WORLD_GONE, EXIT_FAILURE,
                       f'the world is gone: no liveliness for {self.world.silent_s():.1f} s '
                       f'(gone_after_s {self.world.gone_after_s:g}), {where}: it crashed, '
                       'was killed or is cut off; exiting')
        silent = self.clock() - self.last_heard
        if self.silence_s is not None and silent >= self.silence_s:
            since = ('since the node started' if self.joined is None
                     else f'since the last one (the run joined at step {self.joined})')
            return End(Ending.SILENT, EXIT_FAILURE,
                       f'no {self.heard_what} for {self.silence_s:g} s {since} '
                       f'({self.silence_param}): is the world running, with the same '
                       'ROS_DOMAIN_ID and v2v_reliability? Exiting')
        return None
