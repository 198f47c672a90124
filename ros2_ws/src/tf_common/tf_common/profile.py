"""Optional per-node timing (parameter ``profile:=true``) for benchmarks/bench_ros2.py.

A :class:`Profile` sums seconds per named section and counts events (the nodes time their
callbacks in thread CPU seconds, which preemption on a loaded machine does not inflate,
and the world's barrier wait in wall seconds); a node logs it
once at the end as ``profile {json}`` together with the process's CPU seconds (all threads,
DDS included). When profiling is off the nodes hold None and pay nothing.
"""

from __future__ import annotations

import json
import time
from collections import defaultdict


class Profile:
    """Wall-time sums (s) per section and event counts."""

    def __init__(self) -> None:
        self.seconds: dict[str, float] = defaultdict(float)
        self.counts: dict[str, int] = defaultdict(int)
        self.cpu0 = time.process_time()
        self.wall0 = time.perf_counter()

    def add(self, name: str, seconds: float, count: int = 1) -> None:
        self.seconds[name] += seconds
        self.counts[name] += count

    def as_json(self, **extra) -> str:
        return json.dumps({'seconds': dict(self.seconds), 'counts': dict(self.counts),
                           'cpu_s': time.process_time() - self.cpu0,
                           'wall_s': time.perf_counter() - self.wall0, **extra},
                          sort_keys=True)
