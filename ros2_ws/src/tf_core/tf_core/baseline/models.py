"""The SUMO baselines: the ring and the five car-following / lane-changing set-ups.

Only what claim 2 needs differs from SUMO's defaults: the ring (1 km, three 3.4 m lanes, or
one 10.2 m lane for the sublane model), Table 1's vehicle sizes and desired speeds (from our
own initial state, :mod:`tf_core.baseline.sumo_run`), the time gap tau, and the vehicles'
acceleration limits, which are ours (Strategy.ux_max, -Strategy.ux_min) so that SUMO's
vehicles are no more agile than ours. Everything else (Krauss' dawdling sigma = 0.5, IDM's
delta = 4, minGap = 2.5 m, LC2013 / SL2015 lane changing) is SUMO's default.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from ..params import Placement, Road, Strategy, Traffic


@dataclass(frozen=True)
class RingNetwork:
    """The SUMO ring: two half-circle edges of equal length.

    Attributes:
        length: ring length in m (Road.length, 1000 m).
        lanes: number of lanes.
        lane_width: width of one lane in m; lanes x lane_width = 10.2 m, our road width.
        speed_limit: lane speed in m/s. Placement.vd_max (35 m/s): each vehicle's desired
            speed vd is then SUMO's speedFactor vd / speed_limit <= 1 times it.
        closed: (start, end) in m: the right lane (lane 0) is closed to all traffic over
            this stretch of the ring (a lane drop: drivers merge left before it, as SUMO's
            lane changing plans for a lane that ends); None: every lane open.
    """

    length: float = Road.length
    lanes: int = 3
    lane_width: float = Road.width / 3
    speed_limit: float = Placement.vd_max
    closed: tuple[float, float] | None = None

    @property
    def width(self) -> float:
        """Total road width in m."""
        return self.lanes * self.lane_width


@dataclass(frozen=True)
class BaselineModel:
    """One SUMO set-up of the baseline sweep.

    Attributes:
        name: scenario name in the CSVs, e.g. ``sumo_krauss_tau1.0``.
        car_following: SUMO's carFollowModel, ``Krauss`` or ``IDM``.
        tau: desired time gap in s (SUMO's tau; its default is 1.0 s).
        ring: the network.
        lateral_resolution: width of one sublane in m for SUMO's sublane model (SL2015
            lane changing, vehicles free to stay at any lateral position); None for the
            lane-based model (LC2013).
        accel: largest acceleration in m/s^2 (our Strategy.ux_max).
        decel: comfortable deceleration in m/s^2 (our -Strategy.ux_min).
        min_gap: standstill gap in m (SUMO's minGap; its default 2.5 m).
        family: the preset family whose no-nudging scenario gives the vehicles (their
            sizes and desired speeds; on the lanes of the uniform layout).
    """

    name: str
    car_following: str
    tau: float
    ring: RingNetwork = field(default_factory=RingNetwork)
    lateral_resolution: float | None = None
    accel: float = Strategy.ux_max
    decel: float = -Strategy.ux_min
    min_gap: float = 2.5
    family: str = 'paper'

    @property
    def sublane(self) -> bool:
        return self.lateral_resolution is not None


# 0.6 s is the short gap of automated vehicles; 0.65 s is our own T^x (Strategy.time_gap_x).
SHORT_TAU = Strategy.time_gap_x
ONE_LANE = RingNetwork(lanes=1, lane_width=Road.width)
# 0.34 m sublanes: 30 of them on the 10.2 m lane, one tenth of a 3.4 m lane, fine enough
# for Table 1's widths (1.60-1.84 m) to show where vehicles really sit.
SUBLANE_RESOLUTION = Road.width / 30

MODELS: tuple[BaselineModel, ...] = (
    BaselineModel('sumo_krauss_tau1.0', 'Krauss', 1.0),
    BaselineModel(f'sumo_krauss_tau{SHORT_TAU}', 'Krauss', SHORT_TAU),
    BaselineModel('sumo_idm_tau1.0', 'IDM', 1.0),
    BaselineModel(f'sumo_idm_tau{SHORT_TAU}', 'IDM', SHORT_TAU),
    BaselineModel(f'sumo_sublane_tau{SHORT_TAU}', 'Krauss', SHORT_TAU, ring=ONE_LANE,
                  lateral_resolution=SUBLANE_RESOLUTION),
    # our human driver's IDM (params.Traffic) with the vehicles of the mixed-traffic study
    # (docs/mixed_traffic.md): the check of its all-human FD
    BaselineModel('sumo_idm_human', 'IDM', Traffic.idm_time_gap, accel=Traffic.idm_accel,
                  decel=Traffic.idm_decel, min_gap=Traffic.idm_jam_gap, family='authors2019'),
)
# The baselines of claim 2 (make baseline); the others are run by the study they serve.
CLAIM2 = tuple(m.name for m in MODELS if m.name != 'sumo_idm_human')


def model_names() -> list[str]:
    return [m.name for m in MODELS]


def model_by_name(name: str) -> BaselineModel:
    for m in MODELS:
        if m.name == name:
            return m
    raise ValueError(f'unknown baseline {name!r}: accepted are ' + ', '.join(model_names()))
