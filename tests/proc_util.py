"""Process helpers shared by the test tiers that start real node processes.

(``tests/`` is on sys.path: its tiers are packages under it, so this imports as
``proc_util``.)
"""

from __future__ import annotations

import fcntl
import re
import signal
from pathlib import Path

# Fast DDS's shared-memory files: a segment (fastrtps_<16 hex>) or a port (fastrtps_port<N>),
# each with a lock file (suffix _el or _sl) that its live owner holds (flock)
_SHM_LOCK = re.compile(r'^fastrtps_(port\d{1,5}|[0-9a-z]{16})(_el|_sl)$')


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


def clean_fastdds_shm(shm_dir: Path = Path('/dev/shm')) -> list[str]:
    """Remove the shared-memory files of Fast DDS participants whose process is gone (what
    ``fastdds shm clean`` does on a ROS 2 install): a SIGKILLed node leaves its segments and
    ports behind, and the suite SIGKILLs nodes on purpose. A file whose lock a live process
    holds is kept. Returns the names removed."""
    removed = []
    try:
        names = sorted(p.name for p in shm_dir.iterdir())
    except OSError:
        return removed
    for name in names:
        m = _SHM_LOCK.match(name)
        if m is None:
            continue
        lock = shm_dir / name
        try:
            with open(lock, 'ab') as f:
                fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)  # free: its owner is gone
        except OSError:
            continue
        base = name[:-3]
        for each in (base, name) + ((f'sem.{base}_mutex',) if m.group(1).startswith('port')
                                     else ()):
            try:
                (shm_dir / each).unlink()
                removed.append(each)
            except FileNotFoundError:
                pass
    return removed
