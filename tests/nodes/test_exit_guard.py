"""tf_common.exit_guard: a process whose teardown hangs still exits, with its run's status
where Python can act and by SIGALRM where it cannot; one whose teardown ends in time exits
as it would have."""

from __future__ import annotations

import signal
import subprocess
import sys
import time

import pytest

from tf_common.exit_guard import guard_exit

ARM = 'from tf_common.exit_guard import guard_exit; guard_exit("demo", {status}, 0.5, 1.0)\n'
CASES = {
    # a hang that lets go of the GIL (a wait in the middleware, a join): the timer acts
    'hang_without_gil': ('import time; time.sleep(60)', 3),
    # a hang that holds the GIL (a C call that never returns): the kernel acts
    'hang_with_gil': ('import ctypes; ctypes.PyDLL(None).sleep(60)', -signal.SIGALRM),
    # a teardown that ends in time: its own status, no line
    'in_time': ('import sys; sys.exit(4)', 4),
}


def run(body: str, status: int) -> tuple[subprocess.CompletedProcess, float]:
    t0 = time.monotonic()
    proc = subprocess.run([sys.executable, '-c', ARM.format(status=status) + body],
                          capture_output=True, text=True, timeout=30)
    return proc, time.monotonic() - t0


@pytest.mark.parametrize('case', sorted(CASES))
def test_a_hung_teardown_still_exits(case):
    body, expected = CASES[case]
    proc, took = run(body, 3)
    assert proc.returncode == expected, proc.stderr
    assert took < 10, f'{case}: exited after {took:.1f} s'
    if case == 'hang_without_gil':
        assert 'demo: the teardown after the end of the run did not finish within 0.5 s: ' \
               'exiting with status 3' in proc.stderr
        assert 'File "<string>", line 2 in <module>' in proc.stderr  # where it hung
    else:
        assert 'did not finish' not in proc.stderr


@pytest.mark.parametrize('grace_s, backstop_s', [(0.0, 1.0), (1.0, -1.0)])
def test_bad_times_are_refused(grace_s, backstop_s):
    with pytest.raises(ValueError, match='accepted range is > 0 s'):
        guard_exit('demo', 0, grace_s, backstop_s)
