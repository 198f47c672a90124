"""Process helpers shared by the test tiers that start real node processes.

(``tests/`` is on sys.path: its tiers are packages under it, so this imports as
``proc_util``.)
"""

from __future__ import annotations

import signal
from pathlib import Path


def processes_of(log_dir: Path) -> list[int]:
    """Pids of live processes of the run logging to ``log_dir`` (its ROS_LOG_DIR)."""
    tag = f'ROS_LOG_DIR={log_dir}/ros'.encode()
    out = []
    for p in Path('/proc').iterdir():
        if not p.name.isdigit():
            continue
        try:
            env = (p / 'environ').read_bytes()
            state = (p / 'stat').read_text().rsplit(')', 1)[1].split()[0]
        except OSError:
            continue
        if tag in env.split(b'\0') and state != 'Z':
            out.append(int(p.name))
    return out


def default_sigint() -> None:
    """``preexec_fn`` that gives the child the default SIGINT disposition.

    A test suite started as a background job of a non-interactive shell runs with SIGINT
    ignored, every child inherits that, and bash cannot trap a signal ignored on entry:
    the tests that send SIGINT to the launch script would then test nothing but a hang.
    """
    signal.signal(signal.SIGINT, signal.SIG_DFL)
