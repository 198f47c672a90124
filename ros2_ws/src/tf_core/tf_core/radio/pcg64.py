"""numpy's PCG64 stream, drawn where a compiled loop needs it: any draw of a stream by its
index, without the draws before it.

``numpy.random.default_rng`` is a PCG64 generator: a 128-bit linear congruential state,
``s <- s * MULTIPLIER + inc (mod 2^128)`` at every 64-bit draw, whose output is the XSL-RR
permutation of the new state; ``Generator.random`` turns one output into the float64
``(out >> 11) * 2^-53``. After d draws the state is ``A_d s + C_d`` with
``A_d = MULTIPLIER^d`` and ``C_d = inc (MULTIPLIER^(d-1) + ... + 1)``, both mod 2^128, so
with a table of (A_d, C_d) a loop computes the d-th draw from the stream's state directly:
the same 53 bits as the d-th value of ``Generator.random``, and compares them with a
probability as integers (:func:`threshold`), as the float would compare. The radio's
channel (:mod:`tf_core.radio.channel`) draws every link's uniform this way in its loop.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from llvmlite import ir
from numba.core import types
from numba.extending import intrinsic

MULTIPLIER = 0x2360ED051FC65DA44385DF649FCCF645     # PCG's default 128-bit multiplier
_MASK64 = (1 << 64) - 1
_MASK128 = (1 << 128) - 1
_U64 = np.uint64


@intrinsic
def _mul_high(typingctx, a, b):
    """The high 64 bits of the 128-bit product of two uint64 (one machine multiply)."""
    def codegen(context, builder, signature, args):
        wide = ir.IntType(128)
        product = builder.mul(builder.zext(args[0], wide), builder.zext(args[1], wide))
        return builder.trunc(builder.lshr(product, ir.Constant(wide, 64)), ir.IntType(64))
    return types.uint64(types.uint64, types.uint64), codegen


def state_of(rng: np.random.Generator) -> tuple[np.uint64, np.uint64]:
    """(high, low) 64 bits of a PCG64 generator's 128-bit state."""
    if not isinstance(rng.bit_generator, np.random.PCG64):
        raise TypeError(f'a PCG64 generator is needed, not {type(rng.bit_generator).__name__}')
    s = rng.bit_generator.state['state']['state']
    return _U64(s >> 64), _U64(s & _MASK64)


def jumps(rng: np.random.Generator, count: int) -> np.ndarray:
    """(count + 1, 4) uint64: row d holds A_d and C_d (see the module docstring) of
    ``rng``'s stream as (A high, A low, C high, C low), for d = 0 .. count."""
    inc = rng.bit_generator.state['state']['inc']
    out = np.empty((count + 1, 4), dtype=np.uint64)
    a, c = 1, 0
    for d in range(count + 1):
        out[d] = (a >> 64, a & _MASK64, c >> 64, c & _MASK64)
        a, c = (a * MULTIPLIER) & _MASK128, (c * MULTIPLIER + inc) & _MASK128
    return out


@numba.njit(inline='always', cache=True, nogil=True)
def jump(table, d, hi, lo):
    """The state (high, low) d draws after (hi, lo), with ``table`` from :func:`jumps`
    (d at most its count)."""
    a_hi, a_lo, c_hi, c_lo = table[d, 0], table[d, 1], table[d, 2], table[d, 3]
    low = a_lo * lo
    high = _mul_high(a_lo, lo) + a_lo * hi + a_hi * lo
    out_lo = low + c_lo
    carry = _U64(1) if out_lo < low else _U64(0)
    return high + c_hi + carry, out_lo


@numba.njit(inline='always', cache=True, nogil=True)
def bits(hi, lo):
    """The 53 bits that ``Generator.random`` makes its float64 of, for the draw whose new
    state is (hi, lo): the XSL-RR output's top 53 bits, u = bits * 2^-53 in [0, 1)."""
    x = hi ^ lo
    rot = hi >> _U64(58)
    out = (x >> rot) | (x << ((_U64(64) - rot) & _U64(63)))
    return out >> _U64(11)


def threshold(p: float) -> np.uint64:
    """The integer t with u < p exactly when bits < t, for a draw's u = bits * 2^-53 and
    any float p in [0, 1]: t = ceil(p 2^53) (p 2^53 is exact, a power-of-two scaling)."""
    if not 0.0 <= p <= 1.0:
        raise ValueError(f'p={p} is invalid: accepted range is [0, 1]')
    return _U64(math.ceil(p * 9007199254740992.0))
