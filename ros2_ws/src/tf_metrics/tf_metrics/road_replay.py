"""Recompute an open road's measurement from its bag (``tf_replay`` on a bag of an open
road: docs/ros2_runtime.md, "Open roads").

The measurement is the batch engine's (:class:`tf_core.sim.road_measure.RoadMeasure`),
step for step: the move of step k is that of the vehicles of the WorldState of step k - 1,
to their x in the WorldState of step k, or, for those that left in it, to the x that
step took them to (EntryExit's ``left_x``). WorldState and EntryExit carry float64 values,
so a complete bag gives the world's flow exactly: the last line of the run,
``flow_veh_h=<value>``, also printed by ``python -m tf_core.run`` for the same options.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from tf_core.params import load_scenario, road_names
from tf_core.sim.road_measure import RoadMeasure

from . import bag_io


@dataclass(frozen=True)
class RoadReplay:
    """An open road's measurement, recomputed from its bag.

    Attributes:
        bag, scenario, family, seed, steps: the run (K = steps).
        recorded_steps: WorldStates read; missing_steps: the steps 0..K without one.
        complete: every step 0..K has its WorldState.
        entered, left: vehicles that entered and left (EntryExit).
        detector_x: (D,) m; detector_counts: (D,) crossings over the run.
        flow_veh_h: the flow at the most downstream detector over the run, veh/h.
    """

    bag: str
    scenario: str
    family: str
    seed: int
    steps: int
    recorded_steps: int
    missing_steps: tuple[int, ...]
    complete: bool
    entered: int
    left: int
    detector_x: tuple[float, ...]
    detector_counts: tuple[int, ...]
    flow_veh_h: float


def is_open_road(first: bag_io.WorldFrame) -> bool:
    """The WorldState is an open road's (its scenario an open-road preset)."""
    return first.scenario in road_names()


def road_replay(path: str | Path) -> RoadReplay:
    """Recompute the measurement of the open-road run recorded in the bag at ``path``."""
    path = Path(path)
    with bag_io.BagReader(path) as bag:
        frames = {fr.step: fr for fr in bag.world_frames()}
        left_x: dict[int, dict[int, float]] = {}
        entered = left = 0
        for _, _, m in bag.messages([bag_io.ENTRY_EXIT]):
            left_x[int(m.step)] = dict(zip(np.asarray(m.left_id).tolist(),
                                           np.asarray(m.left_x).tolist()))
            entered += len(m.entered_id)
            left += len(m.left_id)
    if not frames:
        raise bag_io.BagError(f'{path}: no {bag_io.WORLD_STATE} message')
    first = frames[min(frames)]
    steps = int(first.run_steps or max(frames))
    s = load_scenario(first.scenario, first.family or None)
    if s.road.length != first.road_length:          # the run's road_length
        s = s.replace(road={'length': float(first.road_length)})
    measure = RoadMeasure(s, steps, 1 + len(s.road.on_ramps))
    missing = [k for k in range(steps + 1) if k not in frames]
    for k in range(1, steps + 1):
        old, new = frames.get(k - 1), frames.get(k)
        if old is None or new is None or not old.vehicle_id.size:
            continue
        at = dict(zip(np.asarray(new.vehicle_id).tolist(), np.asarray(new.x).tolist()))
        at.update(left_x.get(k, {}))
        x_new = np.array([at[v] for v in np.asarray(old.vehicle_id).tolist()])
        measure.on_move(k, np.asarray(old.x, dtype=float), x_new)
    return RoadReplay(
        bag=str(path), scenario=first.scenario, family=first.family or '', seed=first.seed,
        steps=steps, recorded_steps=len(frames), missing_steps=tuple(missing),
        complete=not missing, entered=entered, left=left,
        detector_x=tuple(measure.detector_x.tolist()),
        detector_counts=tuple(int(c) for c in measure.count.sum(axis=1)),
        flow_veh_h=measure.outflow_veh_h())


def summary(r: RoadReplay) -> str:
    """The replay in a few lines; the last is the run's ``flow_veh_h=<value>``."""
    counts = ', '.join(f'{x:g} m: {c}' for x, c in zip(r.detector_x, r.detector_counts))
    return '\n'.join([
        f'bag: {r.bag}',
        f'run: {r.scenario} ({r.family}) seed={r.seed} steps={r.steps}: an open road',
        f'recorded steps: {r.recorded_steps}, missing {len(r.missing_steps)}, '
        f'complete={r.complete}; entered {r.entered}, left {r.left}',
        f'detector crossings: {counts}',
        f'flow_veh_h={r.flow_veh_h}'])
