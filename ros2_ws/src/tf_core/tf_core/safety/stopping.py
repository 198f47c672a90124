"""Stopping distances of the backup policy, and their inverses (docs/safety.md).

The backup policy brakes at the limit d (b = -u_x^b- longitudinally, u = u_y^b laterally)
and stops exactly within the last step. Its stopping distance D_d(v) is exact in the
model's discrete time (not a bound), piecewise linear in v, and what the safety filter's
invariant and the safety-aware strategy (``Strategy.eq12_speed = 'safe_distance'``) use.
"""

from __future__ import annotations

import numpy as np


def stopping_distance(v: np.ndarray, decel: float, time_step: float) -> np.ndarray:
    """D(v), m: the distance covered from speed v (m/s) under the backup policy.

    The backup brakes at ``decel`` for k = floor(v / (decel T)) whole steps and stops
    exactly in the next one (a = -r / T with the rest r = v - k decel T < decel T), so

        D(v) = k^2 decel T^2 / 2 + (k + 1/2) T r,

    piecewise linear in v, continuous and increasing; D(v) = 0 for v <= 0. It lies between
    v^2 / (2 decel) and v^2 / (2 decel) + decel T^2 / 8.
    """
    v = np.maximum(v, 0.0)
    bt = decel * time_step
    k = np.floor(v / bt)
    return 0.5 * k * k * bt * time_step + (k + 0.5) * time_step * (v - k * bt)


def human_stopping_distance(v: np.ndarray, accel: float, decel: float, reaction: float,
                            time_step: float) -> np.ndarray:
    """D_h(v), m: how far a human driver at v m/s goes at its reasonable worst case
    (docs/safety.md, "Human drivers"): ``reaction`` s more at ``accel`` m/s^2, then the
    backup's braking at ``decel``; the numpy form of ``tf_core.model.kernel._human_stop``."""
    return (v * reaction + 0.5 * accel * reaction * reaction
            + stopping_distance(v + accel * reaction, decel, time_step))


def max_next_speed(budget: np.ndarray, decel: float, time_step: float) -> np.ndarray:
    """Largest next speed v' (m/s) with T v' / 2 + D(v') <= budget (m).

    T v' / 2 + D(v') is what a vehicle at speed v covers in the step to v' and braking
    after it, less T v / 2 (so the caller subtracts that). It is continuous, increasing and
    piecewise linear, with slope (k + 1) T on v' in [k b T, (k + 1) b T] and value
    b T^2 (k^2 + k) / 2 at its start; for v' < 0 (moving away) it is T v' / 2.
    """
    t = time_step
    bt2 = decel * t * t
    b = np.asarray(budget, dtype=float)
    pos = np.maximum(b, 0.0)
    k = np.floor(0.5 * (np.sqrt(1.0 + 8.0 * pos / bt2) - 1.0))
    # one correction either way for the rounding of the root
    k = np.where(0.5 * bt2 * (k + 1.0) * (k + 2.0) <= pos, k + 1.0, k)
    k = np.where((k > 0.0) & (0.5 * bt2 * k * (k + 1.0) > pos), k - 1.0, k)
    v = k * decel * t + (pos - 0.5 * bt2 * (k * k + k)) / ((k + 1.0) * t)
    return np.where(b >= 0.0, v, 2.0 * b / t)


def safe_speed(budget: np.ndarray, decel: float, time_step: float) -> np.ndarray:
    """Largest speed v (m/s) with D(v) <= budget (m); 0 where budget <= 0.

    D is piecewise linear with value d T^2 k^2 / 2 at v = k d T and slope (k + 1/2) T.
    """
    t = time_step
    dt2 = decel * t * t
    b = np.maximum(np.asarray(budget, dtype=float), 0.0)
    k = np.floor(np.sqrt(2.0 * b / dt2))
    # one correction either way for the rounding of the root
    k = np.where(0.5 * dt2 * (k + 1.0) ** 2 <= b, k + 1.0, k)
    k = np.where((k > 0.0) & (0.5 * dt2 * k * k > b), k - 1.0, k)
    return k * decel * t + (b - 0.5 * dt2 * k * k) / ((k + 0.5) * t)


def backup_longitudinal(vx: np.ndarray, b: float, time_step: float) -> np.ndarray:
    """a_x of the backup policy, m/s^2: brake at b, stopping exactly within the step."""
    return np.maximum(-b, -vx / time_step)


def backup_lateral(vy: np.ndarray, u: float, time_step: float) -> np.ndarray:
    """a_y of the backup policy, m/s^2: bring v_y to 0, at most u."""
    return np.clip(-vy / time_step, -u, u)
