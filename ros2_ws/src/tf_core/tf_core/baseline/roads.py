"""Our open roads in SUMO's lanes (docs/roads.md): the same road, vehicles and detectors.

**The network** follows our road (:class:`tf_core.params.Road`): a straight motorway of
3.4 m lanes, as many at each x as our width holds, ``round(W(x) / 3.4)`` with halves
rounded down (a lane exists where more than half of it is paved: a lane drop 10.2 -> 6.8
m ends the left lane at the taper's midpoint, a widening by 3.4 m adds a left lane from
the midpoint of one taper to that of the other, and a widening by 1.7 m adds none); an
on-ramp is a ramp edge joining an acceleration lane on the right from x0 to the midpoint
of its end taper, the lane then ending (netconvert's connections: the through lanes
continue, the ending lane has none, so its vehicles change lanes before its end). The
edges have no internal junction lanes and exact lengths, so a vehicle's x is its lane
position plus its edge's start.

**The vehicles** are our arrivals (:func:`tf_core.sim.boundaries.boundaries` with the same
seed): each departs at the time it arrives in ours, with its class (a vType each, our
length and width, SUMO's minGap 2.5 m) and its desired speed (speedFactor v_d / 35 m/s of
a 35 m/s limit; the ramp's limit is its entry speed); upstream vehicles depart on the
first edge, ramp vehicles at the start of a 200 m ramp. ``departLane="best"
departSpeed="max"``: SUMO inserts a vehicle on the lane and at the speed its own safety
allows, and keeps it in its insertion queue while it cannot (the point queue; its length
is measured as ours). ``feed`` sets where upstream vehicles may depart: at x = 0 (``base``)
or anywhere free on the first edge (``random_free``, the upstream 1 km), so that SUMO's
insertion, which caps three lanes well below the bottleneck's flow, is not the bottleneck.

**The measurement** is ours: :class:`tf_core.sim.road_measure.RoadMeasure` on the centres
of the vehicles on the mainline (x = lane position - l / 2 plus the edge's start), step by
step, the vehicles present in both steps; collisions from SUMO's collision output.
"""

from __future__ import annotations

import math
import os
import tempfile
import time
from dataclasses import dataclass

import numpy as np

from ..params import ParameterError, Scenario
from ..road.profile import Profile
from ..sim.boundaries import boundaries
from ..sim.road_measure import RoadMeasure
from . import require_sumo
from .models import BaselineModel
from .sumo_run import SUMO_MIN_GAP, collision_onsets, sumo_options

LANE = 3.4
RAMP_LENGTH = 200.0
SPEED_LIMIT = 35.0
FEEDS = ('base', 'random_free')
# m: the first edge, where upstream vehicles may depart with feed random_free
FEED_LENGTH = 1000.0


@dataclass(frozen=True)
class Section:
    """A stretch [start, end) m of the mainline with ``lanes`` through lanes, and an
    acceleration lane on their right when ``merge``."""

    start: float
    end: float
    lanes: int
    merge: bool


def lanes_at(width: float) -> int:
    """Whole 3.4 m lanes of a road ``width`` m wide: halves rounded down."""
    return max(1, math.floor(width / LANE + 0.5 - 1e-9))


def sections(scenario: Scenario, feed: str = 'base') -> list[Section]:
    """The mainline's sections (see the module doc); with feed ``random_free`` the first
    one ends at ``FEED_LENGTH`` m at the latest."""
    road = scenario.road
    prof = road.profile or ((0.0, road.width),)
    cuts = {0.0, road.length}
    if feed == 'random_free':
        cuts.add(FEED_LENGTH)
    # where W(x) crosses a half lane: the lane count changes there
    for (xa, wa), (xb, wb) in zip(prof, prof[1:]):
        for k in range(1, 10):
            w = LANE * (k - 0.5)
            if (wa - w) * (wb - w) < 0.0 and xb > xa:
                cuts.add(xa + (w - wa) / (wb - wa) * (xb - xa))
    for ramp in road.on_ramps:
        cuts |= {ramp.x0, ramp.x1 + 0.5 * ramp.taper}
    cuts = sorted(c for c in cuts if 0.0 <= c <= road.length)
    profile = Profile.of(road)
    out = []
    for a, b in zip(cuts, cuts[1:]):
        mid = 0.5 * (a + b)
        width = profile.edges_at(np.array([mid]))[1][0]
        merge = any(r.x0 <= mid < r.x1 + 0.5 * r.taper for r in road.on_ramps)
        out.append(Section(a, b, lanes_at(width), merge))
    return out


def plain_xml(scenario: Scenario, feed: str = 'base') -> tuple[str, str, str]:
    """(nodes, edges, connections): SUMO's plain XML of the road."""
    secs = sections(scenario, feed)
    nodes = ['<nodes>'] + [f'    <node id="m{k}" x="{s.start:.3f}" y="0" type="priority"/>'
                           for k, s in enumerate(secs)]
    nodes.append(f'    <node id="m{len(secs)}" x="{secs[-1].end:.3f}" y="0" '
                 'type="priority"/>')
    edges, cons = ['<edges>'], ['<connections>']
    for k, s in enumerate(secs):
        lanes = s.lanes + (1 if s.merge else 0)
        edges.append(f'    <edge id="e{k}" from="m{k}" to="m{k + 1}" numLanes="{lanes}" '
                     f'width="{LANE}" speed="{SPEED_LIMIT}" length="{s.end - s.start:.4f}"/>')
        if k + 1 < len(secs):
            nxt = secs[k + 1]
            shift = 1 if s.merge else 0              # lane 0 of a merge edge: acceleration
            nshift = 1 if nxt.merge else 0
            for lane in range(min(s.lanes, nxt.lanes)):
                cons.append(f'    <connection from="e{k}" to="e{k + 1}" '
                            f'fromLane="{lane + shift}" toLane="{lane + nshift}"/>')
    for r, ramp in enumerate(scenario.road.on_ramps):
        k = next(i for i, s in enumerate(secs) if s.start == ramp.x0)
        nodes.append(f'    <node id="r{r}" x="{ramp.x0 - RAMP_LENGTH:.3f}" y="-40" '
                     'type="priority"/>')
        edges.append(f'    <edge id="ramp{r}" from="r{r}" to="m{k}" numLanes="1" '
                     f'width="{LANE}" speed="{ramp.speed}" length="{RAMP_LENGTH}"/>')
        cons.append(f'    <connection from="ramp{r}" to="e{k}" fromLane="0" toLane="0"/>')
    return ('\n'.join(nodes + ['</nodes>\n']), '\n'.join(edges + ['</edges>\n']),
            '\n'.join(cons + ['</connections>\n']))


def build_network(scenario: Scenario, folder: str, netconvert: str,
                  feed: str = 'base') -> str:
    """Write the plain XML into ``folder``, run netconvert; the .net.xml path."""
    import subprocess
    texts = plain_xml(scenario, feed)
    paths = {name: os.path.join(folder, f'road.{name}.xml') for name in ('nod', 'edg', 'con',
                                                                         'net')}
    for name, text in zip(('nod', 'edg', 'con'), texts):
        with open(paths[name], 'w') as fh:
            fh.write(text)
    cmd = [netconvert, '--node-files', paths['nod'], '--edge-files', paths['edg'],
           '--connection-files', paths['con'], '--output-file', paths['net'],
           '--no-internal-links', 'true', '--no-turnarounds', 'true',
           '--offset.disable-normalization', 'true', '--no-warnings', 'true']
    done = subprocess.run(cmd, capture_output=True, text=True)
    if done.returncode != 0:
        raise RuntimeError(f'netconvert failed ({done.returncode}): '
                           f'{(done.stderr or done.stdout).strip()}')
    return paths['net']


def routes_xml(scenario: Scenario, model: BaselineModel, seed: int, steps: int,
               feed: str = 'base') -> str:
    """The route file: a vType per class, our arrivals as vehicles in order of departure."""
    secs = sections(scenario, feed)
    t = scenario.measurement.time_step
    bounds = boundaries(scenario, seed, steps)
    classes = sorted({(float(a), float(b)) for bd in bounds
                      for a, b in zip(bd.length, bd.width)})
    lines = ['<routes>']
    for k, (length, width) in enumerate(classes):
        lines.append(f'    <vType id="c{k}" length="{length}" width="{width}" '
                     f'minGap="{SUMO_MIN_GAP}" accel="{model.accel}" decel="{model.decel}" '
                     f'tau="{model.tau}" maxSpeed="{SPEED_LIMIT * 1.2}" '
                     f'carFollowModel="{model.car_following}"/>')
    main = ' '.join(f'e{k}' for k in range(len(secs)))
    lines.append(f'    <route id="main" edges="{main}"/>')
    for r, ramp in enumerate(scenario.road.on_ramps):
        k = next(i for i, s in enumerate(secs) if s.start == ramp.x0)
        rest = ' '.join(f'e{i}' for i in range(k, len(secs)))
        lines.append(f'    <route id="ramp{r}" edges="ramp{r} {rest}"/>')
    departures = []
    for b, bd in enumerate(bounds):
        route = 'main' if b == 0 else f'ramp{b - 1}'
        pos = feed if b == 0 else 'base'
        for q in range(bd.step.size):
            cls = classes.index((float(bd.length[q]), float(bd.width[q])))
            departures.append((bd.step[q] * t, b, q, route, cls, bd.desired_speed[q], pos))
    departures.sort()
    for depart, b, q, route, cls, vd, pos in departures:
        lines.append(f'    <vehicle id="b{b}_{q}" type="c{cls}" route="{route}" '
                     f'depart="{depart:.2f}" departLane="best" departSpeed="max" '
                     f'departPos="{pos}" speedFactor="{vd / SPEED_LIMIT:.6f}"/>')
    lines.append('</routes>\n')
    return '\n'.join(lines)


@dataclass(frozen=True)
class SumoRoadRun:
    """One SUMO run of an open road: the counts as :class:`tf_core.sim.open_road.
    OpenRunResult` has them, and our measurement."""

    scenario: str
    model: str
    feed: str
    seed: int
    steps: int
    time_step: float
    arrived: tuple[int, ...]
    entered: tuple[int, ...]
    queued: tuple[int, ...]
    left: int
    present: int
    crashes: int
    wall_time_s: float
    measure: RoadMeasure
    boundary_names: tuple[str, ...]


def run_sumo_road(scenario: Scenario, model: BaselineModel, seed: int,
                  steps: int | None = None, feed: str = 'base') -> SumoRoadRun:
    """Simulate the road in SUMO with our arrivals of ``seed`` for ``steps`` steps."""
    if feed not in FEEDS:
        raise ParameterError(f'feed={feed!r} is invalid: accepted are ' + ', '.join(FEEDS))
    s = scenario
    k_steps = s.measurement.steps if steps is None else int(steps)
    t = s.measurement.time_step
    sumo = require_sumo()
    lib = sumo.libsumo
    start = time.perf_counter()
    secs = sections(s, feed)
    offset = {f'e{k}': sec.start for k, sec in enumerate(secs)}
    bounds = boundaries(s, seed, k_steps)
    names = tuple(b.name for b in bounds)
    measure = RoadMeasure(s, k_steps, len(bounds))
    with tempfile.TemporaryDirectory(prefix='tf_sumo_road_') as folder:
        net = build_network(s, folder, sumo.netconvert, feed)
        routes = os.path.join(folder, 'road.rou.xml')
        with open(routes, 'w') as fh:
            fh.write(routes_xml(s, model, seed, k_steps, feed))
        collisions = os.path.join(folder, 'collisions.xml')
        opts = sumo_options(model, net, routes, collisions, seed, t)
        lib.start(opts + ['--end', f'{k_steps * t + 1e-6:.3f}'])
        try:
            counts = _simulate(lib, s, k_steps, offset, measure, bounds)
        finally:
            lib.close()
        crashes = collision_onsets(collisions, t)
    arrived, entered, left, present = counts
    return SumoRoadRun(scenario=s.name, model=model.name, feed=feed, seed=seed,
                       steps=k_steps, time_step=t, arrived=arrived, entered=entered,
                       queued=tuple(a - e for a, e in zip(arrived, entered)), left=left,
                       present=present, crashes=crashes,
                       wall_time_s=time.perf_counter() - start, measure=measure,
                       boundary_names=names)


def _simulate(lib, s: Scenario, steps: int, offset: dict[str, float], measure: RoadMeasure,
              bounds: list):
    """Step SUMO through the run, measuring as ours does; the counts per boundary (our
    arrivals are SUMO's departure times: a vehicle past it and not inserted is queued)."""
    from libsumo import constants as tc
    v = lib.vehicle
    length: dict[str, float] = {}
    x_old: dict[str, float] = {}
    entered = [0] * len(bounds)
    left = 0
    for k in range(1, steps + 1):
        lib.simulationStep()
        col = (k - 1) // measure.interval_steps
        for vid in lib.simulation.getDepartedIDList():
            v.subscribe(vid, [tc.VAR_ROAD_ID, tc.VAR_LANEPOSITION])
            length[vid] = v.getLength(vid)
            b = int(vid[1:vid.index('_')])
            entered[b] += 1
            measure.entries[b, col] += 1
        left += lib.simulation.getArrivedNumber()
        for b, bd in enumerate(bounds):
            measure.arrivals[b, col] += bd.arrive(k)
            measure.queue[k, b] = bd.arrived - entered[b]
        x_new = {}
        for vid, res in v.getAllSubscriptionResults().items():
            edge = res[tc.VAR_ROAD_ID]
            if edge in offset:
                x_new[vid] = offset[edge] + res[tc.VAR_LANEPOSITION] - 0.5 * length[vid]
        both = [vid for vid in x_new if vid in x_old]
        if both:
            measure.on_move(k, np.array([x_old[i] for i in both]),
                            np.array([x_new[i] for i in both]))
        x_old = x_new
    return tuple(b.arrived for b in bounds), tuple(entered), left, v.getIDCount()
