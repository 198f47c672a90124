"""The V2V radio: the channel (who receives which beacon, when) and each receiver's memory.

The channel (:class:`Channel`) is what the world node runs in place of a perfect radio,
and what the batch engine runs in the same way: every step k each vehicle sends its beacon
(its state at k); the link from a sender to a receiver delivers it ``latency`` steps later
if the two were within ``range_m`` (ring distance) at step k and the link did not lose it
(:class:`tf_core.params.Radio`). All draws come from one ``numpy.random.Generator`` seeded
by the run's seed, one uniform per ordered pair of vehicles per step, in the frame's order,
so that both engines draw the same receptions (none on a radio that loses nothing: no draw
could change a reception there). The compiled loop computes each draw from its index in
the stream (:mod:`tf_core.radio.pcg64`), with no array of n^2 draws. The beacons of step 0
reach every receiver within range without loss: a vehicle joins the ring with a reliable
view of its surroundings (docs/safety.md, "The radio").

A receiver's memory (:class:`Memory`) keeps, per sender, the last beacon it received and
the step it was sent (its age is the difference to now), and its own positions since the
hold window began (for the range rule of :mod:`tf_core.radio.aged_filter`). An entry older than
the hold window (``Radio.hold_steps`` sending steps) is used only while its sender cannot
have left the range since (:func:`entry_status`); otherwise, under assumption H, the sender
was out of range at some step of the window, and the range rule covers it.

The cost per step is one frame for all receivers plus one bit per (receiver, sender): the
receptions travel as a packed bit mask (:func:`pack`, :func:`unpack_rows`), n^2 / 8 bytes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

from ..params import Radio, Road, Strategy
from ..road.neighbours import ring_offset, signed_ring_offset
from ..state import VehicleState
from . import pcg64

# The radio's own random stream: seeded by (run seed, RADIO_STREAM), apart from the
# initial placement's draws.
RADIO_STREAM = 0x7261646F

BEACON_FIELDS = ('x', 'y', 'vx', 'vy')
# A Memory starts with slots for the frames of this many steps beyond the latency (it
# doubles them when more are in use).
RECENT_FRAMES = 8


@dataclass(frozen=True)
class Delivery:
    """The beacons delivered at one step: those sent at ``sent``, to the receivers of
    ``mask``.

    Attributes:
        sent: the step the beacons were sent at (their state's step).
        x, y, vx, vy: (n,) the beacons, m and m/s, in the frame's order.
        mask: (n, n) bool, [receiver, sender]: the receiver got the sender's beacon.
    """

    sent: int
    x: np.ndarray
    y: np.ndarray
    vx: np.ndarray
    vy: np.ndarray
    mask: np.ndarray


@numba.njit(cache=True, nogil=True)
def in_range(x, road_length, range_m):
    """(n, n) bool: ring distance between vehicles i and j at most ``range_m`` (i != j)."""
    n = x.size
    near = np.zeros((n, n), np.bool_)
    for i in range(n):
        for j in range(n):
            if i != j:
                near[i, j] = abs(signed_ring_offset(x[j] - x[i], road_length)) <= range_m
    return near


class Channel:
    """The channel of one run (n vehicles, fixed order): draws, latency, and the join.

    Args:
        radio: the radio's parameters.
        strategy: for Delta (the default range).
        road: the ring road.
        n: number of vehicles.
        seed: the run's seed.
    """

    def __init__(self, radio: Radio, strategy: Strategy, road: Road, n: int,
                 seed: int) -> None:
        self.radio = radio
        self.range_m = radio.reach(strategy)
        self.road_length = road.length
        self.n = n
        self.rng = np.random.default_rng([int(seed), RADIO_STREAM])
        self.p_bg = self.p_gb = 0.0
        self.bad = np.zeros((0, 0), dtype=bool)
        # loss 0: every link within range delivers (u >= 0; with bursts no link is ever bad)
        self.lossy = radio.loss > 0.0
        if self.lossy and radio.loss_model == 'gilbert_elliott':
            # bad -> good with 1 / burst; good -> bad so that the bad share is ``loss``
            self.p_bg = 1.0 / radio.burst
            self.p_gb = min(1.0, radio.loss * self.p_bg / (1.0 - radio.loss))
            self.bad = self.rng.random((n, n)) < radio.loss      # the stationary start
        # the draws of one step by their index in it (pcg64: the same as rng.random's)
        self._jumps = pcg64.jumps(self.rng, n) if self.lossy else np.zeros((0, 4), np.uint64)
        self._thresholds = tuple(map(pcg64.threshold, (radio.loss, self.p_bg, self.p_gb)))
        self._sent: dict[int, Delivery] = {}

    def transmit(self, k: int, state: VehicleState) -> Delivery | None:
        """Send the beacons of step k (``state``); the delivery that arrives at step k.

        Called once per step, in order, from k = 0. At k = 0 the join delivers the step-0
        beacons to every receiver within range; later, the beacons sent ``latency`` steps
        ago arrive where their links did not lose them (None before the first arrives).
        """
        # one draw per link, as (n, n) in C order: those of rng.random((n, n)), computed in
        # the loop from the stream's state, then the stream moved past them
        hi, lo = pcg64.state_of(self.rng) if self.lossy else (np.uint64(0), np.uint64(0))
        beacons = {name: getattr(state, name).copy() for name in BEACON_FIELDS}
        mask = _deliverable(state.x, hi, lo, self._jumps, *self._thresholds, self.bad,
                            self.road_length, self.range_m)
        if self.lossy:
            self.rng.bit_generator.advance(self.n * self.n)
        self._sent[k] = Delivery(sent=k, mask=mask, **beacons)
        due = self._sent.pop(k - self.radio.latency, None)
        if k == 0:
            return Delivery(sent=0, mask=in_range(state.x, self.road_length, self.range_m),
                            **beacons)
        return due


@numba.njit(cache=True, nogil=True)
def _deliverable(x, hi, lo, jumps, loss, p_bg, p_gb, bad, road_length, range_m):
    """Channel.transmit: (n, n) bool, the links within range (:func:`in_range`) that do not
    lose this step's beacons, from one uniform u per link, that of link (i, j) the draw
    i n + j + 1 of the stream whose state is (hi, lo) (``jumps``: :func:`pcg64.jumps` of
    n; size 0: none is lost, loss 0): lost when u < loss; with bursts (``bad`` (n, n),
    else size 0) lost while bad, a bad link staying bad unless u < p_bg and a good one
    turning bad when u < p_gb (``bad`` is updated). u is compared as its 53 bits,
    ``loss``, ``p_bg`` and ``p_gb`` as :func:`pcg64.threshold` s. Every link's draw is
    computed, out of range too: a select, not a branch (faster than skipping them).

    The range test is :func:`tf_core.road.neighbours.signed_ring_offset`'s arithmetic,
    written with selects instead of branches so that the loop over senders compiles to
    vector instructions (the same operations, the same result)."""
    n = x.size
    out = np.empty((n, n), np.bool_)
    half = 0.5 * road_length
    bursty = bad.size > 0
    lossy = jumps.size > 0
    for i in range(n):
        x_i, row = x[i], out[i]
        for j in range(n):
            a = x[j] - x_i
            d = a + road_length if a < 0.0 else a          # ring_offset
            d = d - road_length if d >= half else d         # signed_ring_offset
            row[j] = abs(d) <= range_m
        row[i] = False
        if not lossy:
            continue
        if bursty:
            for j in range(n):
                s_hi, s_lo = pcg64.jump(jumps, j + 1, hi, lo)
                u = pcg64.bits(s_hi, s_lo)
                bad[i, j] = u >= p_bg if bad[i, j] else u < p_gb
                row[j] = row[j] and not bad[i, j]
        else:
            for j in range(n):
                s_hi, s_lo = pcg64.jump(jumps, j + 1, hi, lo)
                row[j] = row[j] & (pcg64.bits(s_hi, s_lo) >= loss)
        hi, lo = pcg64.jump(jumps, n, hi, lo)              # the next row's draws
    return out


def pack(mask: np.ndarray) -> np.ndarray:
    """(n, n) bool -> (n * ceil(n / 8),) uint8, row by row (receiver by receiver)."""
    return np.packbits(mask, axis=1).ravel()


def unpack_rows(packed: np.ndarray, n: int, rows: np.ndarray) -> np.ndarray:
    """The (E, n) bool masks of receivers ``rows`` ((E,) positions in the frame) out of
    :func:`pack`'s bytes; ValueError when the bytes do not fit n vehicles."""
    width = (n + 7) // 8
    if packed.size != n * width:
        raise ValueError(f'delivered has {packed.size} bytes ({n * width} expected) for {n} '
                         'vehicles')
    return np.unpackbits(packed.reshape(n, width)[rows], axis=1, count=n).astype(bool)


@numba.njit(cache=True, nogil=True)
def _store(sent, mask, step):
    """Memory.receive: ``step`` where ``mask`` is set and newer (a select per entry)."""
    for r in range(mask.shape[0]):
        row, got = sent[r], mask[r]
        for j in range(mask.shape[1]):
            held = row[j]
            row[j] = step if got[j] and step > held else held


@numba.njit(cache=True, nogil=True)
def _expire(sent, before):
    """Memory.record_own: drop the entries of beacons sent before step ``before``."""
    for r in range(sent.shape[0]):
        for j in range(sent.shape[1]):
            if sent[r, j] < before:
                sent[r, j] = -1


@numba.njit(cache=True, nogil=True)
def _holds(sent, step):
    """Whether an entry of ``sent`` is of ``step``."""
    for r in range(sent.shape[0]):
        for j in range(sent.shape[1]):
            if sent[r, j] == step:
                return True
    return False


# entry_status: a receiver's entry of a sender is usable at step k, not usable at k, or not
# usable at k nor at any later step while the receiver holds it
USABLE, UNUSABLE, GONE = 1, 0, -1
# m: how far the range test must fail for GONE, far beyond the rounding of the positions
# (~1e-13 m): the later steps, whose advances are only larger, then fail it too
GONE_MARGIN = 1e-6


@numba.njit(cache=True, nogil=True)
def entry_status(sent, beacon_x, beacon_vx, own_then, own_now, own_vx, k, latency, anchor,
                 range_m, road_length, a, b, t):
    """Whether a receiver may use its last beacon of a sender at step k: :data:`USABLE`,
    :data:`UNUSABLE`, or :data:`GONE` (unusable at every later step too).

    It may when the beacon was sent within the hold window (``sent >= anchor``), or when
    the sender cannot have left the range at any sending step since: then a beacon not
    received was lost, not out of range, and the sender's worst case from its beacon is
    still the bound to keep (assumption H is not needed for it). That test fails for good
    once it fails beyond rounding while the receiver cannot have gone round: the window's
    anchor, the sender's largest advance (its v_x >= 0) and the receiver's own advance
    (eq. (13) keeps v_x >= 0; not round the ring, the offset is the whole advance) only
    grow with k.

    Args: the beacon's sending step, x (m) and v_x (m/s); the receiver's x then and now
    (m) and its v_x now (m/s); the step k, the latency K, the window's anchor step; the
    range, m; L, m; u_x^b+ and -u_x^b-, m/s^2; T, s.
    """
    if sent < 0:
        return UNUSABLE
    if sent >= anchor:
        return USABLE
    if 2.0 * range_m >= road_length:
        return USABLE              # every vehicle is within range of every other
    d = signed_ring_offset(beacon_x - own_then, road_length)   # at its sending step
    tau = (k - latency - sent) * t                # to the newest sending step
    if (k - sent) * t * (own_vx + 0.5 * b * (k - sent) * t) >= 0.5 * road_length:
        return UNUSABLE            # the receiver may have gone round: its advance unknown
    ahead = tau * beacon_vx + 0.5 * a * tau * tau  # the sender's largest advance
    back = ring_offset(own_now - own_then, road_length)   # the receiver's advance (>= 0)
    if d + ahead <= range_m and d - back >= -range_m:
        return USABLE
    if ((beacon_vx >= 0.0 and d + ahead > range_m + GONE_MARGIN)
            or d - back < -range_m - GONE_MARGIN):
        return GONE
    return UNUSABLE


@numba.njit(cache=True, nogil=True)
def held_status(r, j, i, sent, frames, own_now, own_vx, k, latency, anchor, range_m,
                road_length, a, b, t):
    """:func:`entry_status` of receiver r's (frame position i, at ``own_now``, ``own_vx``)
    entry of sender j in a :class:`Memory`'s ``sent`` and ``frames``."""
    s = sent[r, j]
    slot = s & (frames.shape[0] - 1)
    return entry_status(s, frames[slot, j, 0], frames[slot, j, 2], frames[slot, i, 0],
                        own_now, own_vx, k, latency, anchor, range_m, road_length, a, b, t)


@numba.njit(cache=True, nogil=True)
def held_valid(r, j, i, sent, frames, own_now, own_vx, k, latency, anchor, range_m,
               road_length, a, b, t):
    """Whether :func:`held_status` is :data:`USABLE` (the same arguments)."""
    return held_status(r, j, i, sent, frames, own_now, own_vx, k, latency, anchor, range_m,
                       road_length, a, b, t) == USABLE


def horizon(radio: Radio, strategy: Strategy, road: Road, time_step: float) -> int | None:
    """Steps after which a beacon can never be used again (:func:`entry_status`): it is
    older than the hold window, and so old that the receiver may have gone round the ring
    whatever its speed (its braking alone covers half the ring); None when every vehicle
    is within range of every other (then a beacon stays usable at any age)."""
    if 2.0 * radio.reach(strategy) >= road.length:
        return None
    # one step more than the root: the comparison in entry_status is then beyond rounding
    braking = math.ceil(math.sqrt(road.length / -strategy.ux_min) / time_step) + 1
    return max(radio.latency + radio.hold_steps, braking)


class Memory:
    """What the radio of each of E receivers delivered: per sender, the step of the last
    beacon it received, and the beacons themselves, once per sending step.

    ``sent`` (E, n) in the frame's order: the step of each sender's last beacon (-1: none,
    or none that can be used any more, see ``horizon``). The beacons are the frames
    delivered, x, y, vx, vy of every vehicle at a sending step: ``frames`` (S, n, 4), the
    frame of step s in slot ``s & (S - 1)`` (S a power of two; ``steps`` (S,): the step
    each slot holds, -1: none). ``x``, ``y``, ``vx``, ``vy``
    and ``own_then`` (the receiver's x when each beacon was sent) are (E, n) copies of
    what the entries hold. A receiver's own column is never used (it knows its own state).
    Which entries are used: :func:`entry_status`.

    Args:
        receivers: (E,) the receivers' positions in the frame.
        n: number of vehicles in the frame.
        radio: the radio (its latency and hold window).
        horizon: steps after which a beacon can never be used again (:func:`horizon`):
            every S / 2 steps the entries older than that are dropped, and S > 2 horizon,
            so a frame is overwritten only when no entry holds it. None: entries are kept
            at any age, and S doubles when a frame still held would be overwritten.
    """

    def __init__(self, receivers: np.ndarray, n: int, radio: Radio,
                 horizon: int | None = None) -> None:
        self.receivers = np.asarray(receivers, dtype=np.int64)
        e = self.receivers.size
        self.latency, self.hold, self.horizon = radio.latency, radio.hold_steps, horizon
        self.sent = np.full((e, n), -1, dtype=np.int64)
        span = 2 * horizon + 2 if horizon is not None else radio.latency + RECENT_FRAMES
        size = 1 << max(3, span.bit_length())
        self.frames = np.zeros((size, n, len(BEACON_FIELDS)))
        self.steps = np.full(size, -1, dtype=np.int64)      # the step each slot holds
        self._expired = 0                                  # the last step entries expired
        self._newest = -1                                  # the newest step received
        self._own_x: dict[int, np.ndarray] = {}

    def _held(self, field: int) -> np.ndarray:
        got = self.frames[self.sent & (self.steps.size - 1), np.arange(self.sent.shape[1]),
                          field]
        return np.where(self.sent >= 0, got, 0.0)

    x = property(lambda self: self._held(0))
    y = property(lambda self: self._held(1))
    vx = property(lambda self: self._held(2))
    vy = property(lambda self: self._held(3))

    @property
    def own_then(self) -> np.ndarray:
        got = self.frames[self.sent & (self.steps.size - 1), self.receivers[:, None], 0]
        return np.where(self.sent >= 0, got, 0.0)

    def anchor(self, k: int) -> int:
        """The first sending step of the hold window that serves step k."""
        return max(0, k - self.latency - self.hold + 1)

    def _grow(self) -> None:
        """Twice the slots, each frame moved to its slot among them."""
        size = 2 * self.steps.size
        frames, steps = np.zeros((size, *self.frames.shape[1:])), np.full(size, -1, np.int64)
        for slot in np.flatnonzero(self.steps >= 0):
            new = self.steps[slot] & (size - 1)
            frames[new], steps[new] = self.frames[slot], self.steps[slot]
        self.frames, self.steps = frames, steps

    def receive(self, delivery: Delivery, mask: np.ndarray) -> None:
        """Store the beacons that ``mask`` ((E, n) bool) says each receiver got (none of a
        delivery beyond the horizon of the newest one: they could not be used)."""
        d = delivery
        self._newest = max(self._newest, d.sent)
        if self.horizon is not None and d.sent < self._newest - self.horizon:
            return
        slot = d.sent & (self.steps.size - 1)
        while (self.horizon is None and self.steps[slot] not in (-1, d.sent)
               and _holds(self.sent, self.steps[slot])):
            self._grow()
            slot = d.sent & (self.steps.size - 1)
        if self.steps[slot] != d.sent:
            for field, name in enumerate(BEACON_FIELDS):
                self.frames[slot, :, field] = getattr(d, name)
            self.steps[slot] = d.sent
        _store(self.sent, np.ascontiguousarray(mask), d.sent)

    def record_own(self, k: int, own_x: np.ndarray) -> None:
        """The receivers' own positions at step k ((E,), m); forgets those before the
        hold window of step k (they serve no later step), and drops the entries beyond
        the horizon every S / 2 steps."""
        self._own_x[k] = np.array(own_x, dtype=np.float64)
        for old in [s for s in self._own_x if s < self.anchor(k)]:
            del self._own_x[old]
        if self.horizon is not None and k - self._expired >= self.steps.size // 2:
            _expire(self.sent, k - self.horizon)
            self._expired = k

    def obstacle(self, k: int, own_x: np.ndarray, range_m: float,
                 road_length: float) -> np.ndarray:
        """(E,) m: how far ahead of each receiver (at step k) a vehicle it does not hear
        may be stopped: the range beyond its position at the window's anchor step."""
        if 2.0 * range_m >= road_length:
            return np.full(self.receivers.size, np.inf)
        a = self.anchor(k)
        start = self._own_x.get(a)
        if start is None:
            raise ValueError(f'no own position of step {a} recorded (needed at step {k})')
        travelled = (np.asarray(own_x) - start) % road_length
        return range_m - travelled
