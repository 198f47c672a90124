"""``tf_replay``: recompute a recorded run's metrics from its WorldState messages.

The measurement is the batch engine's (:func:`tf_core.sim.engine.run`), step for step: the
SafetyMonitor observes the state at step 0 and then every step 1..K; a FlowLog observes the
transitions k-1 -> k for k in 1..K of the vehicles (not the obstacles, STATUS_OBSTACLE) and
gives the FlowWindow of K steps and window W.
WorldState carries float64 values, so a complete recording gives the live run's numbers
exactly (bit for bit).

Also checked, when the bag holds them: every recorded ``Metrics`` message with
``complete=True`` is recomputed over its own window (``window_steps`` steps ending at its
``step``) and compared field by field.

An open road's bag gets the open road's measurement instead (:mod:`tf_metrics.road_replay`:
its detectors, and as the last line the run's ``flow_veh_h=<value>``).

    tf_replay BAG [--steps K] [--window W] [--detector-x X] [--json] [--check]
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from tf_common.status import traffic
from tf_core.safety.monitor import SafetyMonitor
from tf_core.sim.detector import FlowLog

from . import bag_io, road_replay

# Fields compared between a recomputation and a recorded Metrics message.
COMPARED = ('density_veh_km', 'flow_veh_h', 'space_mean_flow_veh_h', 'mean_speed_m_s',
            'detector_crossings', 'crashes', 'road_exits')


@dataclass(frozen=True)
class MetricsCheck:
    """One recorded Metrics message against its recomputation."""

    step: int
    window_steps: int
    recorded: dict[str, float]
    replayed: dict[str, float]
    equal: bool
    max_rel_diff: float


@dataclass(frozen=True)
class ReplayResult:
    """The run's measurement recomputed from a bag (RunResult's field names), and checks.

    ``complete`` is True when the bag holds every step 0..steps without a gap or repeat.
    ``world_crashes``/``world_road_exits`` are the last WorldState's own counters.
    """

    bag: str
    scenario: str
    n: int
    seed: int
    steps: int
    window: int
    detector_x: float
    density_veh_km: float
    flow_veh_h: float
    space_mean_flow_veh_h: float
    mean_speed_m_s: float
    detector_crossings: int
    crashes: int
    road_exits: int
    first_step: int
    last_step: int
    recorded_steps: int
    missing_steps: tuple[int, ...]
    repeated_steps: tuple[int, ...]
    complete: bool
    world_crashes: int
    world_road_exits: int
    metrics_checks: tuple[MetricsCheck, ...] = field(default=())

    @property
    def metrics_equal(self) -> bool:
        """True when every recorded complete Metrics message was reproduced exactly."""
        return all(c.equal for c in self.metrics_checks)


def _settings(bag: bag_io.BagReader, first: bag_io.WorldFrame, steps: int | None,
              window: int | None, detector_x: float | None,
              metrics: list[dict[str, Any]]) -> tuple[int | None, int | None, float]:
    """(K, W, detector x): arguments, the WorldState's run settings, the bag's custom data,
    the recorded Metrics, the scenario preset, in this order."""
    if steps is None and first.run_steps:
        steps = first.run_steps
    if window is None and first.run_window:
        window = first.run_window
    if detector_x is None and first.detector_x is not None:
        detector_x = first.detector_x
    custom = bag.info().custom_data
    if steps is None and 'trafficfluid.steps' in custom:
        steps = int(custom['trafficfluid.steps'])
    if window is None and 'trafficfluid.window' in custom:
        window = int(custom['trafficfluid.window'])
    if window is None:
        full = [m for m in metrics if m['complete']]
        if full:
            window = int(full[-1]['window_steps'])
    preset = None
    try:
        from tf_core.params import load_scenario
        preset = load_scenario(first.scenario)
    except Exception:  # not a preset name: fall back to the defaults below
        preset = None
    if window is None and preset is not None:
        window = preset.measurement.window
    if detector_x is None and 'trafficfluid.detector_x' in custom:
        detector_x = float(custom['trafficfluid.detector_x'])
    if detector_x is None and metrics:
        detector_x = float(metrics[-1]['detector_x'])
    if detector_x is None:
        det = None if preset is None else preset.measurement.detector_x
        detector_x = 0.5 * first.road_length if det is None else det % first.road_length
    return steps, window, float(detector_x)


def replay(path: str | Path, steps: int | None = None, window: int | None = None,
           detector_x: float | None = None) -> ReplayResult:
    """Recompute the measurement of the run recorded in the bag at ``path``.

    Args:
        path: the bag directory.
        steps: K, the run's last step (default: the WorldState's ``steps``, the bag's
            custom data, else the last recorded step).
        window: W (default: the WorldState's ``window``, custom data, the recorded
            Metrics' window_steps, the scenario preset's window); capped at K as the
            engine does.
        detector_x: detector position, m (default: the WorldState's ``detector_x``,
            custom data, Metrics, preset, L/2).
    """
    path = Path(path)
    with bag_io.BagReader(path) as bag:
        metrics = bag.metrics()
        frames = bag.world_frames()
        first = next(frames, None)
        if first is None:
            raise bag_io.BagError(f'{path}: no {bag_io.WORLD_STATE} message')
        k_req, w_req, det = _settings(bag, first, steps, window, detector_x, metrics)
        L, vehicles = first.road_length, traffic(first)
        n = int(vehicles.sum())
        monitor = SafetyMonitor(L, first.road_width)
        monitor.observe(first.vehicle_state())
        log = FlowLog(time_step=first.time_step, road_length=L, detector_x=det, n=n)
        safety = {first.step: (monitor.crashes, monitor.road_exits)}
        missing: list[int] = list(range(0, first.step))
        repeated: list[int] = []
        prev = first
        last_world = first
        for fr in frames:
            if k_req is not None and fr.step > k_req:
                break
            if fr.step <= prev.step:
                repeated.append(fr.step)
                continue
            if fr.step != prev.step + 1:
                missing.extend(range(prev.step + 1, fr.step))
            else:
                log.observe(fr.step, prev.x[vehicles], fr.x[vehicles], fr.vx[vehicles])
            monitor.observe(fr.vehicle_state())
            safety[fr.step] = (monitor.crashes, monitor.road_exits)
            prev = last_world = fr
    last = prev.step
    k_steps = last if k_req is None else k_req
    if last < k_steps:
        missing.extend(range(last + 1, k_steps + 1))
    w = min(w_req if w_req is not None else k_steps, k_steps) if k_steps > 0 else 1
    flow = log.window(max(k_steps, 1), max(w, 1))[0]
    complete = not missing and not repeated and first.step == 0 and last == k_steps
    checks = tuple(_check(m, log, safety) for m in metrics
                   if m['complete'] and m['step'] <= last)
    return ReplayResult(
        bag=str(path), scenario=first.scenario, n=n, seed=first.seed, steps=k_steps,
        window=w, detector_x=det, density_veh_km=flow.density_veh_km,
        flow_veh_h=flow.flow_veh_h, space_mean_flow_veh_h=flow.space_mean_flow_veh_h,
        mean_speed_m_s=flow.mean_speed_m_s, detector_crossings=flow.crossings,
        crashes=monitor.crashes, road_exits=monitor.road_exits, first_step=first.step,
        last_step=last, recorded_steps=len(safety), missing_steps=tuple(missing),
        repeated_steps=tuple(repeated), complete=complete,
        world_crashes=last_world.crashes, world_road_exits=last_world.road_exits,
        metrics_checks=checks)


def _check(m: dict[str, Any], log: FlowLog,
           safety: dict[int, tuple[int, int]]) -> MetricsCheck:
    step, w = int(m['step']), int(m['window_steps'])
    recorded = {k: m[k] for k in COMPARED}
    flow, gaps = log.window(step, w) if w > 0 else (None, 0)
    if flow is None or gaps or step not in safety:
        return MetricsCheck(step, w, recorded, {}, False, math.inf)
    crashes, exits = safety[step]
    replayed = {'density_veh_km': flow.density_veh_km, 'flow_veh_h': flow.flow_veh_h,
                'space_mean_flow_veh_h': flow.space_mean_flow_veh_h,
                'mean_speed_m_s': flow.mean_speed_m_s,
                'detector_crossings': flow.crossings, 'crashes': crashes, 'road_exits': exits}
    equal = all(_same(recorded[k], replayed[k]) for k in COMPARED)
    rel = max(_rel(recorded[k], replayed[k]) for k in COMPARED)
    return MetricsCheck(step, w, recorded, replayed, equal, rel)


def _same(a: float, b: float) -> bool:
    return (a == b) or (isinstance(a, float) and isinstance(b, float)
                        and math.isnan(a) and math.isnan(b))


def _rel(a: float, b: float) -> float:
    a, b = float(a), float(b)
    if _same(a, b):
        return 0.0
    if not (math.isfinite(a) and math.isfinite(b)):
        return math.inf
    return abs(a - b) / max(abs(a), abs(b), 1e-300)


def _summary(r: ReplayResult) -> str:
    lines = [f'bag: {r.bag}',
             f'run: scenario={r.scenario} n={r.n} seed={r.seed} steps={r.steps} '
             f'window={r.window} detector_x={r.detector_x:g} m',
             f'recorded steps: {r.recorded_steps} ({r.first_step}..{r.last_step}), '
             f'missing {len(r.missing_steps)}, repeated {len(r.repeated_steps)}, '
             f'complete={r.complete}',
             f'density_veh_km        {r.density_veh_km:.6g}',
             f'flow_veh_h            {r.flow_veh_h:.6g}',
             f'space_mean_flow_veh_h {r.space_mean_flow_veh_h:.6g}',
             f'mean_speed_m_s        {r.mean_speed_m_s:.6g}',
             f'detector_crossings    {r.detector_crossings}',
             f'crashes               {r.crashes} (world counter: {r.world_crashes})',
             f'road_exits            {r.road_exits} (world counter: {r.world_road_exits})']
    if r.metrics_checks:
        bad = [c for c in r.metrics_checks if not c.equal]
        lines.append(f'recorded Metrics (complete): {len(r.metrics_checks)}, reproduced '
                     f'exactly: {len(r.metrics_checks) - len(bad)}')
        for c in bad[:5]:
            lines.append(f'  step {c.step} (window {c.window_steps}): max rel diff '
                         f'{c.max_rel_diff:.3g}; recorded {c.recorded} replayed {c.replayed}')
    return '\n'.join(lines)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog='tf_replay', description=__doc__.split('\n\n')[0])
    p.add_argument('bag', help='the bag directory (rosbag2, mcap or sqlite3)')
    p.add_argument('--steps', type=int, help='K, the last step of the run')
    p.add_argument('--window', type=int, help='W, steps of the flow window')
    p.add_argument('--detector-x', type=float, help='detector position, m')
    p.add_argument('--json', action='store_true', help='print the result as JSON')
    p.add_argument('--check', action='store_true',
                   help='exit 1 unless the bag is complete and every recorded Metrics '
                        'message is reproduced exactly')
    a = p.parse_args(argv)
    try:
        with bag_io.BagReader(a.bag) as bag:
            first = next(bag.world_frames(), None)
        if first is not None and road_replay.is_open_road(first):
            return _open_road(a)
        r = replay(a.bag, steps=a.steps, window=a.window, detector_x=a.detector_x)
    except (bag_io.BagError, FileNotFoundError) as err:
        print(f'tf_replay: {err}', file=sys.stderr)
        return 2
    if a.json:
        d = asdict(r)
        d['missing_steps'] = list(r.missing_steps)
        d['metrics_equal'] = r.metrics_equal
        print(json.dumps(d, indent=2, default=float))
    else:
        print(_summary(r))
    if a.check and not (r.complete and r.metrics_equal):
        return 1
    return 0


def _open_road(a: argparse.Namespace) -> int:
    """tf_replay on an open road's bag (tf_metrics.road_replay): its own measurement."""
    if a.steps is not None or a.window is not None or a.detector_x is not None:
        print('tf_replay: --steps, --window and --detector-x are invalid on an open road\'s '
              'bag: accepted only on a ring (its detectors are the road\'s)', file=sys.stderr)
        return 2
    r = road_replay.road_replay(a.bag)
    if a.json:
        print(json.dumps(asdict(r), indent=2))
    else:
        print(road_replay.summary(r))
    return 1 if a.check and not r.complete else 0


if __name__ == '__main__':
    sys.exit(main())
