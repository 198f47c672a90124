"""The last guarantee of a node's end: once its part of the run is over, the process exits
within a bounded time, whatever the middleware's teardown does. Pure Python (no rclpy).

A node's run ends in :func:`tf_common.runtime.run_main`; what follows (``destroy_node``,
``rclpy.try_shutdown``, the interpreter's exit with the middleware's own destructors) is
the middleware's, and a hang there would leave a process that did all of its work and
never exits: the launch script waits for it, a test times out. :func:`guard_exit` arms
two watches when that teardown starts:

1. a Python timer (``grace_s``): it writes one line and every thread's stack to stderr
   (the node's log: where the teardown hung), then ``os._exit(status)``, the status the
   node's run gave. It runs whenever the hung call lets go of the GIL.
2. SIGALRM with its default action (``grace_s + backstop_s``): the kernel ends the
   process (status 128 + 14) even where the timer cannot run: a call that holds the GIL,
   or the C++ destructors after the interpreter has finalised.

A teardown that ends in time exits as it would have: neither watch fires.
"""

from __future__ import annotations

import faulthandler
import os
import signal
import threading

EXIT_GRACE_S = 10.0      # the longest teardown after a node's end of the run (s)
BACKSTOP_S = 5.0         # then, the kernel's SIGALRM this much later (s)


def guard_exit(prog: str, status: int, grace_s: float = EXIT_GRACE_S,
               backstop_s: float = BACKSTOP_S) -> threading.Timer:
    """From now on this process exits within ``grace_s`` (with ``status``) or, failing that,
    ``grace_s + backstop_s`` (killed by SIGALRM). Returns the timer (started, a daemon).

    Args:
        prog: the executable's name for the line.
        status: the exit status of the node's run.
        grace_s: the teardown's time, s (> 0).
        backstop_s: the kernel's margin after it, s (> 0).
    """
    if not (grace_s > 0 and backstop_s > 0):
        raise ValueError(f'grace_s={grace_s!r}, backstop_s={backstop_s!r} are invalid: '
                         'accepted range is > 0 s each')

    def expire() -> None:
        os.write(2, (f'{prog}: the teardown after the end of the run did not finish within '
                     f'{grace_s:g} s: exiting with status {status}; the stacks of its '
                     'threads follow\n').encode())
        faulthandler.dump_traceback(all_threads=True)
        os._exit(status)

    timer = threading.Timer(grace_s, expire)
    timer.daemon = True
    timer.start()
    signal.signal(signal.SIGALRM, signal.SIG_DFL)
    signal.setitimer(signal.ITIMER_REAL, grace_s + backstop_s)
    return timer
