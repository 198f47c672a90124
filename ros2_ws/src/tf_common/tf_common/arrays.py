"""numpy <-> message array fields, the fast way (measured with rclpy 7.1.6).

A float64[] field is an ``array.array('d')``: filling it from ``array.array('d',
a.tobytes())`` takes ~4 us for 450 values (assigning the ndarray ~240 us), and
``np.frombuffer`` on a received field is a zero-copy, read-only view.
"""

from __future__ import annotations

import array

import numpy as np


def f64(a: np.ndarray) -> array.array:
    """A float64[] field value from an array."""
    return array.array('d', np.ascontiguousarray(a, dtype=np.float64).tobytes())


def u32(a: np.ndarray) -> array.array:
    """A uint32[] field value from an array."""
    return array.array('I', np.ascontiguousarray(a, dtype=np.uint32).tobytes())


def u8(a: np.ndarray) -> array.array:
    """A uint8[] field value from an array."""
    return array.array('B', np.ascontiguousarray(a, dtype=np.uint8).tobytes())


def view_f64(field: array.array) -> np.ndarray:
    """A read-only float64 view of a received float64[] field."""
    return np.frombuffer(field, dtype=np.float64)


def view_u32(field: array.array) -> np.ndarray:
    """A read-only uint32 view of a received uint32[] field."""
    return np.frombuffer(field, dtype=np.uint32)
