"""The speed colour scale shared by the pictures and the RViz markers (numpy only).

Vehicles are coloured by their longitudinal speed as a percentage of their desired speed,
100 vx / v_d, as the paper's Fig. 1-2 label them: warm (red, orange, yellow) below the
desired speed (hindered vehicles, which nudge), blue at or above it (vehicles at their
desired speed, or faster because they are nudged). The scale is piecewise linear between
the stops below and clipped to [PCT_MIN, PCT_MAX].
"""

from __future__ import annotations

import numpy as np

# (speed in % of desired speed, (r, g, b)) stops of the scale.
SPEED_STOPS: tuple[tuple[float, tuple[float, float, float]], ...] = (
    (0.0, (0.55, 0.05, 0.10)),     # standing: dark red
    (40.0, (0.90, 0.25, 0.10)),    # red-orange
    (75.0, (0.98, 0.60, 0.10)),    # orange
    (95.0, (0.98, 0.88, 0.25)),    # yellow: a bit slower than desired
    (97.5, (0.62, 0.86, 0.45)),    # yellow-green: the short way from yellow to blue
    (100.0, (0.45, 0.72, 0.95)),   # light blue: at the desired speed
    (120.0, (0.08, 0.20, 0.62)),   # dark blue: nudged above it (cap 1 + alpha = 120 %)
)
PCT_MIN = SPEED_STOPS[0][0]
PCT_MAX = SPEED_STOPS[-1][0]
ROAD_EDGE_RGB = (0.15, 0.15, 0.15)
DETECTOR_RGB = (0.85, 0.0, 0.55)
OBSTACLE_RGB = (0.45, 0.45, 0.45)   # an obstacle has no desired speed to colour it by
# the roof marks of mixed traffic's kinds (docs/mixed_traffic.md): a human driver, an
# emergency vehicle; a CAV has none
HUMAN_RGB = (1.0, 1.0, 1.0)
EMERGENCY_RGB = (0.1, 0.3, 1.0)


def speed_pct(vx: np.ndarray, desired_speed: np.ndarray) -> np.ndarray:
    """100 vx / v_d (%), elementwise; NaN where v_d <= 0 (an obstacle: the colour map
    draws it in OBSTACLE_RGB)."""
    vx, vd = np.broadcast_arrays(np.asarray(vx, dtype=float),
                                 np.asarray(desired_speed, dtype=float))
    return np.divide(100.0 * vx, vd, out=np.full(vx.shape, np.nan), where=vd > 0.0)


def speed_rgb(pct: np.ndarray) -> np.ndarray:
    """(n, 3) RGB in [0, 1] of speeds in % of the desired speed."""
    p = np.clip(np.asarray(pct, dtype=float), PCT_MIN, PCT_MAX)
    xs = np.array([s for s, _ in SPEED_STOPS])
    cols = np.array([c for _, c in SPEED_STOPS])
    return np.stack([np.interp(p, xs, cols[:, i]) for i in range(3)], axis=-1)


def speed_cmap():
    """The scale as a matplotlib colormap over [0, 1] = [PCT_MIN, PCT_MAX] %."""
    from matplotlib.colors import LinearSegmentedColormap
    span = PCT_MAX - PCT_MIN
    return LinearSegmentedColormap.from_list(
        'tf_speed_pct', [((s - PCT_MIN) / span, c) for s, c in SPEED_STOPS],
        N=512).with_extremes(bad=OBSTACLE_RGB)


def speed_norm():
    """matplotlib Normalize of the scale (PCT_MIN..PCT_MAX %)."""
    from matplotlib.colors import Normalize
    return Normalize(vmin=PCT_MIN, vmax=PCT_MAX, clip=True)
