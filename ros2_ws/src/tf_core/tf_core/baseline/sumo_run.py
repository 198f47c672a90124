"""One SUMO run on the ring: our initial vehicles, K steps, our detector, SUMO's collisions.

The n vehicles are those of our own no-nudging scenario
(:func:`tf_core.sim.placement.initial_state` with the same seed: Table 1 classes, three
zones, desired speed v_d = 25 + 10 y(0) / W m/s), placed with SUMO's standstill gap: zone k
becomes lane k (zone 0, the slowest, the right lane), or, on the sublane model's single
10.2 m lane, the vehicle keeps its lateral position. All start at rest at t = 0. Flow is our
detector's: :func:`tf_core.sim.detector.crossings` of the vehicles' centres at x = L/2 over
the last ``window`` steps. Crashes are the onsets of collisions in SUMO's collision output (a
pair that stays in collision counts once, as in :class:`tf_core.safety.monitor.SafetyMonitor`),
with SUMO set to detect only real contact (no gap left) and to let the vehicles carry on, so
that n stays constant.
"""

from __future__ import annotations

import dataclasses
import math
import os
import tempfile
import time
import xml.etree.ElementTree as ET
from dataclasses import dataclass

import numpy as np

from ..params import Incident, Obstacle, ParameterError, load_scenario
from ..sim.detector import crossings
from ..sim.placement import initial_state, zone_layout
from ..state import VehicleState
from . import require_sumo
from .models import BaselineModel
from .network import build_network, edge_offsets, edges

# SUMO's default minGap (standstill gap, m), the largest of the vehicle types used here.
SUMO_MIN_GAP = 2.5
# Initial bumper-to-bumper gap in m: SUMO refuses to insert a vehicle closer than minGap to
# its leader, and the 0.1 m margin keeps the rounding of the XML positions from doing so.
PLACEMENT_GAP = SUMO_MIN_GAP + 0.1
# Our no-nudging scenario is the source of the vehicles (sizes, zones, desired speeds).
SOURCE_SCENARIO = 'no_nudging'
# Lateral histogram of the sublane model: bins of this width in m across the road.
LATERAL_BIN = 0.34
# No vehicle starts within this distance in m of an edge end: across an edge end SUMO's
# sublane model takes any vehicle of the lane as leader or follower, whatever its lateral
# position, so vehicles of different zones there need SUMO's minGap between them.
EDGE_CLEARANCE = 0.5 * PLACEMENT_GAP


@dataclass(frozen=True)
class SumoRun:
    """One run's FD point, safety count and (sublane model) lateral positions.

    Attributes:
        density_veh_km: n / L.
        flow_veh_h: detector crossings per hour over the window.
        mean_speed_m_s: mean over the window of the space-mean speed.
        detector_crossings: crossings counted in the window.
        crashes: collision onsets from SUMO's collision output, whole run.
        vehicles: vehicles in the simulation at the last step (n unless SUMO lost some).
        wall_time_s: wall-clock time of the run, s.
        lateral_y: (window, n) lateral positions in m from the right road edge over the
            window, sublane model only (else None).
    """

    density_veh_km: float
    flow_veh_h: float
    mean_speed_m_s: float
    detector_crossings: int
    crashes: int
    vehicles: int
    wall_time_s: float
    lateral_y: np.ndarray | None = None

    @property
    def space_mean_flow_veh_h(self) -> float:
        return self.density_veh_km * self.mean_speed_m_s * 3.6


def closure_obstacle(model: BaselineModel) -> tuple[Obstacle, ...]:
    """The closed stretch of the right lane as an obstacle of our placement (so that no
    vehicle starts on it), or none."""
    ring = model.ring
    if ring.closed is None:
        return ()
    start, end = ring.closed
    return (Obstacle(x=0.5 * (start + end), y=0.5 * ring.lane_width, length=end - start,
                     width=ring.lane_width),)


def initial_vehicles(model: BaselineModel, n: int, seed: int) -> VehicleState:
    """Our no-nudging initial state (the model's family) for (n, seed) with SUMO's gap, off
    a closed lane;
    ParameterError if the n vehicles do not fit in the ring's lanes (zones)."""
    ring = model.ring
    scenario = load_scenario(SOURCE_SCENARIO, model.family,
                             road={'length': ring.length, 'width': ring.width},
                             placement={'min_gap': PLACEMENT_GAP, 'layout': 'uniform',
                                        'zone_width': ring.width / 3},
                             obstacles=closure_obstacle(model))
    zones, _ = zone_layout(scenario, n)
    if zones != 3:
        raise ParameterError(f'n={n} is invalid: more than three lanes\' worth of vehicles '
                             f'(gap {PLACEMENT_GAP} m) on a {ring.length} m ring')
    state = initial_state(scenario, n, seed).take(np.arange(n))
    zone = np.floor(state.y / (ring.width / 3)).astype(int)
    x = clear_edge_ends(state.x, state.length, zone, ring.length,
                        list(edge_offsets(ring).values()), PLACEMENT_GAP)
    return dataclasses.replace(state, x=x)


def clear_edge_ends(x: np.ndarray, length: np.ndarray, zone: np.ndarray, ring_length: float,
                    ends: list[float], gap: float) -> np.ndarray:
    """Centres in m moved so that no vehicle comes within EDGE_CLEARANCE of an edge end
    (SUMO's sublane model refuses to insert such a vehicle): each moves forward until its
    rear is that far past the end, and the vehicles ahead of it in its zone move on as
    needed to keep ``gap`` m.

    Raises ParameterError when a zone then no longer fits in the ring.
    """
    out = x.copy()
    for z in np.unique(zone):
        idx = np.flatnonzero(zone == z)
        rear = np.mod(x[idx] - 0.5 * length[idx], ring_length)
        order = np.argsort(rear)
        rear, lengths = rear[order], length[idx][order]
        # Unwrap from the rear after the zone's largest free space, which no move crosses.
        free = np.mod(np.roll(rear, -1) - rear - lengths, ring_length)
        first = (int(np.argmax(free)) + 1) % idx.size
        rear, lengths, order = (np.roll(a, -first) for a in (rear, lengths, order))
        origin = rear[0]
        u = np.mod(rear - origin, ring_length)
        marks = np.sort(np.mod(np.asarray(ends) - origin, ring_length))
        marks = np.concatenate([marks, marks + ring_length])
        for k in range(idx.size):
            if k:
                u[k] = max(u[k], u[k - 1] + lengths[k - 1] + gap)
            across = marks[(marks + EDGE_CLEARANCE > u[k])
                           & (marks - EDGE_CLEARANCE < u[k] + lengths[k])]
            if across.size:
                u[k] = across[-1] + EDGE_CLEARANCE
        if u[-1] + lengths[-1] + gap > ring_length + (u[0] if idx.size > 1 else 0.0):
            raise ParameterError(f'{idx.size} vehicles in one lane do not fit in '
                                 f'{ring_length} m once clear of the edge ends')
        out[idx[order]] = np.mod(origin + u + 0.5 * lengths, ring_length)
    return out


def fits(model: BaselineModel, n: int, seeds: list[int]) -> bool:
    """Whether n vehicles of every seed's draw can be placed on the model's ring at t = 0
    (clearing the edge ends depends on the draw)."""
    try:
        for seed in seeds:
            initial_vehicles(model, n, seed)
    except ParameterError:
        return False
    return True


def routes_xml(model: BaselineModel, state: VehicleState, steps: int,
               time_step: float) -> str:
    """SUMO's route file: one vehicle type per Table 1 class, the n vehicles at t = 0."""
    ring = model.ring
    # Each route repeats the ring more often than the fastest vehicle can drive it.
    laps = math.ceil(steps * time_step * ring.speed_limit / ring.length) + 2
    lines = ['<routes>']
    classes = sorted({(float(a), float(b)) for a, b in zip(state.length, state.width)})
    lateral = ' latAlignment="arbitrary"' if model.sublane else ''
    for k, (length, width) in enumerate(classes):
        lines.append(f'    <vType id="c{k}" length="{length}" width="{width}" '
                     f'minGap="{model.min_gap}" accel="{model.accel}" decel="{model.decel}" '
                     f'tau="{model.tau}" maxSpeed="{ring.speed_limit}" '
                     f'carFollowModel="{model.car_following}"{lateral}/>')
    ids = edges(ring)
    for start, edge in enumerate(ids):
        ring_edges = [ids[(start + i) % len(ids)] for i in range(len(ids) * laps)]
        lines.append(f'    <route id="from_{edge}" edges="{" ".join(ring_edges)}"/>')
    offsets = edge_offsets(ring)
    starts = np.array(list(offsets.values()))
    fronts = np.mod(state.x + 0.5 * state.length, ring.length)
    # Leaders first: SUMO's sublane model refuses some vehicles inserted behind-first.
    for i in np.argsort(-fronts, kind='stable'):
        length, width = float(state.length[i]), float(state.width[i])
        front = float(fronts[i])
        edge = ids[int(np.searchsorted(starts, front, side='right')) - 1]
        if model.sublane:
            lane, lat = 0, f' departPosLat="{state.y[i] - 0.5 * ring.width:.3f}"'
        else:
            lane, lat = int(state.y[i] // ring.lane_width), ''
        lines.append(f'    <vehicle id="v{i}" type="c{classes.index((length, width))}" '
                     f'route="from_{edge}" depart="0" departLane="{lane}" '
                     f'departPos="{front - offsets[edge]:.3f}" departSpeed="0"{lat} '
                     f'speedFactor="{state.desired_speed[i] / ring.speed_limit:.6f}"/>')
    lines.append('</routes>\n')
    return '\n'.join(lines)


def collision_onsets(path: str, time_step: float) -> int:
    """Collision onsets in SUMO's collision output: a pair reported at time t counts unless
    it was also reported at t - time_step (a lasting contact counts once, as ours)."""
    if not os.path.exists(path) or os.path.getsize(path) == 0:
        return 0
    by_time: dict[float, set[tuple[str, str]]] = {}
    for c in ET.parse(path).getroot().iter('collision'):
        pair = tuple(sorted((c.get('collider'), c.get('victim'))))
        by_time.setdefault(float(c.get('time')), set()).add(pair)
    onsets, previous, last_time = 0, set(), None
    for t in sorted(by_time):
        if last_time is None or t - last_time > 1.5 * time_step:
            previous = set()
        onsets += len(by_time[t] - previous)
        previous, last_time = by_time[t], t
    return onsets


def sumo_options(model: BaselineModel, net: str, routes: str, collisions: str, seed: int,
                 time_step: float) -> list[str]:
    """SUMO's command line for the run (SUMO's defaults except where said)."""
    opts = ['sumo', '--net-file', net, '--route-files', routes,
            '--step-length', f'{time_step}', '--seed', f'{seed}',
            # Vehicles stuck in a jam stay (SUMO would teleport them after 300 s).
            '--time-to-teleport', '-1',
            # Only contact is a collision (SUMO's default also flags gaps < minGap), and a
            # collision is recorded, not resolved by removing vehicles.
            '--collision.mingap-factor', '0', '--collision.action', 'warn',
            '--collision-output', collisions,
            '--no-step-log', 'true', '--no-warnings', 'true', '--duration-log.disable', 'true']
    if model.sublane:
        opts += ['--lateral-resolution', f'{model.lateral_resolution:.4f}']
    return opts


def run_sumo(model: BaselineModel, n: int, seed: int, steps: int = 6000, window: int = 1500,
             time_step: float = 0.2, incidents: tuple[Incident, ...] = ()) -> SumoRun:
    """Simulate n vehicles of ``seed`` on the model's ring for ``steps`` steps.

    ``incidents``: vehicle i of our initial state is SUMO's ``v{i}``; from step s on it is
    told to stop (SUMO brakes it at its deceleration, our u_x^b-, as our backup policy
    does) and to change lanes no more, and it stays stopped.

    Raises SumoMissing without SUMO, ParameterError if n does not fit or an incident names
    a vehicle beyond n, RuntimeError if SUMO cannot insert every vehicle at t = 0.
    """
    for inc in incidents:
        if max(inc.vehicles) >= n:
            raise ParameterError(f'incident vehicle {max(inc.vehicles)} is invalid: accepted '
                                 f'are the ids 0..{n - 1}')
    # SUMO inserts the vehicles in step 1, so the first transition that can be observed is
    # the one into step 2.
    if not 0 < window < steps:
        raise ParameterError(f'window={window} is invalid: accepted range is [1, {steps - 1}]')
    sumo = require_sumo()
    lib = sumo.libsumo
    ring = model.ring
    start = time.perf_counter()
    state = initial_vehicles(model, n, seed)
    with tempfile.TemporaryDirectory(prefix='tf_sumo_') as folder:
        net = build_network(ring, folder, sumo.netconvert)
        routes = os.path.join(folder, 'ring.rou.xml')
        with open(routes, 'w') as fh:
            fh.write(routes_xml(model, state, steps, time_step))
        collisions = os.path.join(folder, 'collisions.xml')
        lib.start(sumo_options(model, net, routes, collisions, seed, time_step))
        try:
            measured = _simulate(lib, model, state, steps, window, incidents)
        finally:
            lib.close()
        crashes = collision_onsets(collisions, time_step)
    flow_crossings, speed_sum, vehicles, lateral = measured
    return SumoRun(density_veh_km=n / (ring.length / 1000.0),
                   flow_veh_h=flow_crossings * 3600.0 / (window * time_step),
                   mean_speed_m_s=speed_sum / window, detector_crossings=flow_crossings,
                   crashes=crashes, vehicles=vehicles,
                   wall_time_s=time.perf_counter() - start,
                   lateral_y=lateral)


def _simulate(lib, model: BaselineModel, state: VehicleState, steps: int, window: int,
              incidents: tuple[Incident, ...]) -> tuple[int, float, int, np.ndarray | None]:
    """Step SUMO; (crossings and sum of space-mean speeds over the window, vehicles at the
    end, lateral positions over the window)."""
    ring = model.ring
    ids = [f'v{i}' for i in range(state.n)]
    offsets = edge_offsets(ring)
    half_length = 0.5 * state.length
    detector_x = 0.5 * ring.length
    v = lib.vehicle

    def centres() -> np.ndarray:
        front = np.array([offsets[v.getRoadID(i)] + v.getLanePosition(i) for i in ids])
        return np.mod(front - half_length, ring.length)

    lateral = np.empty((window, state.n)) if model.sublane else None
    # SUMO's state after step k is ours at step k - 1 (it inserts in step 1)
    breakdowns = {inc.step + 1: inc.vehicles for inc in incidents}
    total, speed_sum, x_old = 0, 0.0, None
    for k in range(1, steps + 1):
        lib.simulationStep()
        if k == 1 and lib.vehicle.getIDCount() != state.n:
            raise RuntimeError(f'SUMO inserted {lib.vehicle.getIDCount()} of {state.n} '
                               f'vehicles at t = 0 ({model.name})')
        for i in breakdowns.get(k, ()):
            v.setLaneChangeMode(ids[i], 0)
            v.setSpeed(ids[i], 0.0)
        if k < steps - window:
            continue
        x_new = centres()
        if x_old is not None:
            total += crossings(x_old, x_new, detector_x, ring.length)
            speed_sum += float(np.mean([v.getSpeed(i) for i in ids]))
            if lateral is not None:
                row = k - (steps - window) - 1
                lateral[row] = [v.getLateralLanePosition(i) + 0.5 * ring.width for i in ids]
        x_old = x_new
    return total, speed_sum, v.getIDCount(), lateral
