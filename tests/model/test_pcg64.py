"""numpy's PCG64 stream by index (tf_core.radio.pcg64): each draw the same as
Generator.random's, and its comparison with a probability the same as the float's."""

from __future__ import annotations

import numba
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tf_core.radio import pcg64


@numba.njit(cache=False)
def _draws(table, hi, lo, indices):
    """The uniforms of the draws ``indices`` (each in 1 .. the table's count) from the
    state (hi, lo)."""
    out = np.empty(indices.size)
    for c in range(indices.size):
        s_hi, s_lo = pcg64.jump(table, indices[c], hi, lo)
        out[c] = pcg64.bits(s_hi, s_lo) * (1.0 / 9007199254740992.0)
    return out


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**63 - 1), st.integers(0, 2**31 - 1), st.integers(0, 50),
       st.data())
def test_any_draw_by_its_index_is_generator_randoms_draw(seed, stream, before, data):
    rng = np.random.default_rng([seed, stream])
    rng.random(before)                                  # any place in the stream
    count = 300
    table = pcg64.jumps(rng, count)
    indices = np.array(data.draw(st.lists(st.integers(1, count), min_size=1, max_size=40)))
    hi, lo = pcg64.state_of(rng)
    expected = rng.random(count)[indices - 1]
    assert np.array_equal(_draws(table, hi, lo, indices), expected)


def test_the_last_jump_is_where_the_draws_leave_the_stream():
    rng = np.random.default_rng(4)
    table = pcg64.jumps(rng, 17)
    hi, lo = pcg64.state_of(rng)
    s_hi, s_lo = pcg64.jump(table, 17, hi, lo)
    rng.random(17)
    assert (s_hi, s_lo) == pcg64.state_of(rng)
    assert pcg64.jump(table, 0, hi, lo) == (hi, lo)


@settings(max_examples=500, deadline=None)
@given(st.floats(0.0, 1.0), st.integers(0, 2**53 - 1))
def test_the_integer_threshold_compares_as_the_float(p, bits):
    u = bits * 2.0**-53
    assert (np.uint64(bits) < pcg64.threshold(p)) == (u < p)


@pytest.mark.parametrize('p', [-1e-12, 1.0 + 1e-12, float('nan')])
def test_a_probability_outside_the_unit_interval_is_refused(p):
    with pytest.raises(ValueError, match='accepted range'):
        pcg64.threshold(p)


def test_another_bit_generator_is_refused():
    with pytest.raises(TypeError, match='PCG64'):
        pcg64.state_of(np.random.Generator(np.random.MT19937(1)))
