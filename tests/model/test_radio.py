"""The V2V radio: the reception model, the receivers' memory, and the aged filter's safety."""

import copy
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tf_core.params import HOLD_RISK, ParameterError, Radio, load_scenario
from tf_core.radio.aged_filter import Receivers
from tf_core.radio.channel import RADIO_STREAM, Channel, Delivery, Memory, horizon, in_range, \
    pack, unpack_rows
from tf_core.road.neighbours import RingOrder
from tf_core.sim import engine
from tf_core.state import VehicleState

FAMILY, SCENARIO = 'authors2019', 'nominal_nudging'


def _scenario(**radio):
    return load_scenario(SCENARIO, FAMILY, radio=radio)


def _ring(n, length=1000.0, seed=0):
    """n vehicles spread round the ring, moving at 20-30 m/s."""
    rng = np.random.default_rng(seed)
    x = np.sort(rng.uniform(0.0, length, n))
    return VehicleState(vehicle_id=np.arange(n), x=x, y=rng.uniform(1.0, 9.0, n),
                        vx=rng.uniform(20.0, 30.0, n), vy=np.zeros(n), length=np.full(n, 4.0),
                        width=np.full(n, 1.8), desired_speed=np.full(n, 30.0))


def _binomial_ok(lost, links, p, z=5.0):
    """``lost`` of ``links`` within z standard deviations of the binomial mean."""
    mean, sd = links * p, math.sqrt(links * p * (1.0 - p))
    return abs(lost - mean) <= z * sd


@pytest.mark.parametrize('loss', [0.1, 0.3, 0.5])
def test_seeded_loss_rate_is_inside_its_binomial_interval(loss):
    sc = _scenario(loss=loss)
    state = _ring(60)
    ch = Channel(sc.radio, sc.strategy, sc.road, state.n, seed=7)
    ch.transmit(0, state)                                  # the join: no loss
    near = in_range(state.x, sc.road.length, sc.radio.reach(sc.strategy))
    lost = links = 0
    for k in range(1, 41):
        d = ch.transmit(k, state)
        lost += int((near & ~d.mask).sum())
        links += int(near.sum())
    assert links > 50_000
    assert _binomial_ok(lost, links, loss)


def test_receptions_are_drawn_from_the_seed():
    sc = _scenario(loss=0.3)
    state = _ring(30)

    def masks(seed):
        ch = Channel(sc.radio, sc.strategy, sc.road, state.n, seed)
        return [ch.transmit(k, state).mask for k in range(5)]

    same, again, other = masks(3), masks(3), masks(4)
    assert all(np.array_equal(a, b) for a, b in zip(same, again))
    assert not all(np.array_equal(a, b) for a, b in zip(same[1:], other[1:]))


def test_range_cuts_receptions_and_a_loss_free_link_delivers_every_beacon():
    sc = _scenario(range_m=50.0)
    state = _ring(80)
    d = np.mod(state.x[None, :] - state.x[:, None], sc.road.length)
    dist = np.minimum(d, sc.road.length - d)
    ch = Channel(sc.radio, sc.strategy, sc.road, state.n, seed=1)
    for k in range(3):
        mask = ch.transmit(k, state).mask
        assert not mask[dist > 50.0].any()
        off_diagonal = ~np.eye(state.n, dtype=bool)
        assert mask[(dist <= 50.0) & off_diagonal].all()
        assert not mask.diagonal().any()


@pytest.mark.parametrize('loss_model', ['bernoulli', 'gilbert_elliott'])
def test_each_delivery_is_the_rule_applied_to_the_channels_own_draws(loss_model):
    """The compiled mask against numpy: a link delivers when its sender is within the range
    (ring distance, np.mod) and its draw keeps it (u >= loss; with bursts, the link's
    good/bad chain), never to the sender itself; vehicles at equal x included."""
    sc = _scenario(loss=0.3, range_m=120.0, loss_model=loss_model)
    state = _ring(80, seed=3)
    state = state.replace(x=np.concatenate([state.x[:70], np.full(10, state.x[5])]))
    ch = Channel(sc.radio, sc.strategy, sc.road, state.n, seed=11)
    ch.transmit(0, state)
    length, reach = sc.road.length, sc.radio.reach(sc.strategy)
    offset = np.mod(state.x[None, :] - state.x[:, None], length)
    near = np.minimum(offset, length - offset) <= reach
    np.fill_diagonal(near, False)
    bad = ch.bad.copy()
    for k in range(1, 30):
        draws = np.random.Generator(type(ch.rng.bit_generator)())
        draws.bit_generator.state = ch.rng.bit_generator.state
        u = draws.random((state.n, state.n))
        if loss_model == 'gilbert_elliott':
            bad = np.where(bad, u >= ch.p_bg, u < ch.p_gb)
            kept = ~bad
        else:
            kept = u >= sc.radio.loss
        delivery = ch.transmit(k, state)                   # latency 0: this step's
        assert delivery.sent == k and np.array_equal(delivery.mask, near & kept)
        if loss_model == 'gilbert_elliott':
            assert np.array_equal(ch.bad, bad)


@pytest.mark.parametrize('loss_model', ['bernoulli', 'gilbert_elliott'])
def test_a_radio_that_loses_nothing_delivers_every_link_in_range_and_draws_nothing(loss_model):
    """Loss 0: each step delivers exactly the links within range, and the channel's stream
    is left where the seed put it (a draw could change no reception)."""
    sc = _scenario(loss=0.0, range_m=120.0, loss_model=loss_model)
    ch = Channel(sc.radio, sc.strategy, sc.road, 50, seed=5)
    untouched = np.random.default_rng([5, RADIO_STREAM]).bit_generator.state
    for k in range(5):
        state = _ring(50, seed=k)
        mask = ch.transmit(k, state).mask
        assert np.array_equal(mask, in_range(state.x, sc.road.length, 120.0))
    assert ch.rng.bit_generator.state == untouched


def test_latency_delivers_each_beacon_k_steps_late_after_the_join():
    sc = _scenario(latency=2)
    ch = Channel(sc.radio, sc.strategy, sc.road, 20, seed=1)
    states = [_ring(20, seed=s) for s in range(6)]
    out = [ch.transmit(k, s) for k, s in enumerate(states)]
    assert out[0].sent == 0 and np.array_equal(out[0].x, states[0].x)   # the join
    assert out[1] is None
    for k in range(2, 6):
        assert out[k].sent == k - 2
        assert np.array_equal(out[k].x, states[k - 2].x)


def test_gilbert_elliott_keeps_its_loss_and_bursts():
    radio = dict(loss=0.3, loss_model='gilbert_elliott', burst=5.0)
    sc = _scenario(**radio)
    state = _ring(40, length=80.0)         # everyone within range of everyone
    sc = sc.replace(road={'length': 80.0}, strategy={'interaction_range': 39.0})
    ch = Channel(sc.radio, sc.strategy, sc.road, state.n, seed=2)
    lost = np.array([~ch.transmit(k, state).mask for k in range(1, 301)])
    off = ~np.eye(state.n, dtype=bool)
    share = lost[:, off].mean()
    assert abs(share - 0.3) < 0.02
    # mean run of losses on a link: burst steps
    runs = []
    for link in lost[:, off].T[:200]:
        edges = np.diff(np.concatenate(([0], link.astype(int), [0])))
        runs += list(np.flatnonzero(edges == -1) - np.flatnonzero(edges == 1))
    assert 4.0 < np.mean(runs) < 6.0


def test_pack_round_trip_and_wrong_size():
    rng = np.random.default_rng(0)
    mask = rng.random((13, 13)) < 0.5
    packed = pack(mask)
    assert packed.dtype == np.uint8 and packed.size == 13 * 2
    assert np.array_equal(unpack_rows(packed, 13, np.arange(13)), mask)
    rows = np.array([11, 2, 5])
    assert np.array_equal(unpack_rows(packed, 13, rows), mask[rows])
    with pytest.raises(ValueError, match=r'delivered has 25 bytes \(26 expected\) for 13 '):
        unpack_rows(packed[:-1], 13, rows)


def test_memory_keeps_the_newest_beacon_and_the_hold_window():
    radio = Radio(latency=1, loss=0.5, hold=3)
    mem = Memory(np.array([0, 1]), 3, radio)
    beacons = {name: np.array([1.0, 2.0, 3.0]) + k for k, name in
               enumerate(('x', 'y', 'vx', 'vy'))}
    mask = np.array([[False, True, True], [True, False, False]])
    mem.receive(Delivery(sent=4, mask=mask, **beacons), mask)
    older = {name: a + 100.0 for name, a in beacons.items()}
    mem.receive(Delivery(sent=2, mask=np.ones((3, 3), bool), **older), np.ones((2, 3), bool))
    assert mem.sent.tolist() == [[2, 4, 4], [4, 2, 2]]
    assert mem.x[0, 1] == 2.0 and mem.x[0, 0] == 101.0
    assert mem.anchor(10) == 10 - 1 - 3 + 1
    with pytest.raises(ParameterError, match='radio.loss'):
        Radio(loss=1.0)
    with pytest.raises(ParameterError, match='radio.latency'):
        Radio(latency=-1)


def test_hold_defaults_follow_the_stated_risk():
    assert Radio().hold_steps == 1 and Radio(range_m=50.0).hold_steps == 1
    for p in (0.1, 0.3, 0.5):
        h = Radio(loss=p).hold_steps
        assert p ** h <= HOLD_RISK * (1 + 1e-9) < p ** (h - 1)


def test_range_rule_obstacle_is_measured_from_the_window_start():
    radio = Radio(range_m=100.0, latency=1)
    mem = Memory(np.array([0]), 2, radio)
    mem.record_own(0, np.array([990.0]))
    mem.record_own(1, np.array([5.0]))
    # H = 1, K = 1: the window of step k starts at sending step k - 1
    assert mem.obstacle(1, np.array([5.0]), 100.0, 1000.0)[0] == pytest.approx(85.0)
    mem.record_own(2, np.array([20.0]))
    assert mem.obstacle(2, np.array([20.0]), 100.0, 1000.0)[0] == pytest.approx(85.0)
    assert np.isinf(mem.obstacle(2, np.array([20.0]), 500.0, 1000.0)[0])


def test_the_default_radio_is_perfect_and_delta_range_is_the_default():
    sc = load_scenario(SCENARIO, FAMILY)
    assert sc.radio.perfect(sc.strategy)
    assert _scenario(range_m=sc.strategy.interaction_range).radio.perfect(sc.strategy)
    assert not _scenario(latency=1).radio.perfect(sc.strategy)
    a = engine.run(sc, 60, 1, steps=150, record=True)
    b = engine.run(_scenario(range_m=sc.strategy.interaction_range), 60, 1, steps=150,
                   record=True)
    for name in a.trajectory:
        assert np.array_equal(a.trajectory[name], b.trajectory[name], equal_nan=True)


def test_the_safety_layer_needs_a_perfect_radio():
    with pytest.raises(ParameterError, match='imperfect radio'):
        load_scenario(SCENARIO, FAMILY, strategy={'safety': 'layer'}, radio={'loss': 0.1})


def test_a_subset_of_receivers_computes_what_the_batch_computes_for_them():
    """The basis of distributed = batch: a host's memory (no horizon, as a CAV's may be
    restarted) and the reference kernel give the rows of the batch engine's local one."""
    sc = _scenario(loss=0.3, latency=1, range_m=100.0)
    n = 40
    state = engine.init(sc, n, 5)
    ag = engine.AgedStrategy(sc, n, 5)
    subset = np.array([3, 17, 18, 39])
    host = Memory(subset, n, sc.radio)
    for k in range(120):
        ring = RingOrder.of(state.x)
        delivery = ag.channel.transmit(k, state)
        if delivery is not None:
            ag.memory.receive(delivery, delivery.mask)
            host.receive(delivery, delivery.mask[subset])
        ag.memory.record_own(k, state.x)
        host.record_own(k, state.x[subset])
        fixed = (state.length, state.width, state.desired_speed, state.vehicle_id)
        own = {name: getattr(state, name) for name in ('x', 'y', 'vx', 'vy')}
        fx, fy, _, _ = ag.receivers.commands(ag.memory, k, own, *fixed, index=(state.x, ring))
        mine = {name: a[subset] for name, a in own.items()}
        hx, hy, _, _ = ag.receivers.commands(host, k, mine, *fixed)
        assert np.array_equal(hx, fx[subset]) and np.array_equal(hy, fy[subset])
        state = engine.step(state, engine.applied(fx, fy), sc)


LOCAL_CASES = [  # (family, scenario, radio, n, seed, road length or None, safety)
    ('authors2019', 'nominal_nudging', dict(loss=0.3, latency=1), 150, 1, None, 'filter'),
    ('authors2019', 'nominal_nudging', dict(loss=0.3, latency=1), 420, 2, None, 'filter'),
    ('authors2019', 'moderate_nudging', dict(loss=0.5, latency=2, range_m=50.0), 200, 3, None,
     'filter'),
    ('authors2019', 'no_nudging', dict(loss=0.3, loss_model='gilbert_elliott', burst=8.0),
     120, 4, None, 'filter'),
    ('paper', 'nominal_widened', dict(loss=0.1, range_m=100.0), 250, 5, None, 'filter'),
    ('authors2019+safe_following', 'nominal_nudging', dict(latency=2), 200, 6, None,
     'filter'),
    ('authors2019', 'nominal_nudging', dict(loss=0.3, latency=1), 150, 7, None, 'none'),
    # every vehicle within range of every other: beacons usable at any age
    ('authors2019', 'nominal_nudging', dict(loss=0.4, range_m=600.0), 80, 8, None, 'filter'),
    # a short ring: views reaching round it are taken whole
    ('authors2019', 'nominal_nudging', dict(loss=0.3, latency=1, range_m=40.0), 25, 9, 100.0,
     'filter'),
]


@pytest.mark.parametrize('family, scenario, radio, n, seed, length, safety', LOCAL_CASES)
def test_the_local_views_give_the_reference_commands_bit_for_bit(family, scenario, radio, n,
                                                                 seed, length, safety):
    """local_receivers_kernel (the batch engine's) against receivers_kernel (every receiver
    on its whole view, from a memory of its own: the local kernel drops the entries it finds
    unusable for good): fx, fy, changed and fallbacks equal at every step, from the start
    past the memory's horizon, for the strategy's commands and for adversarial ones."""
    strategy = {'safety': safety}
    road = {}
    if length is not None:
        road = {'road': {'length': length}}
        strategy['interaction_range'] = 0.45 * length
    sc = load_scenario(scenario, family, radio=radio, strategy=strategy, **road)
    s = sc.strategy
    state = engine.init(sc, n, seed)
    ag = engine.AgedStrategy(sc, n, seed)
    whole = copy.deepcopy(ag.memory)
    rng = np.random.default_rng(seed)
    ring = RingOrder.of(state.x)
    dropped = 0
    for k in range(160):
        delivery = ag.channel.transmit(k, state)
        for memory in (ag.memory, whole):
            if delivery is not None:
                memory.receive(delivery, delivery.mask)
            memory.record_own(k, state.x)
        dropped = max(dropped, int(((whole.sent >= 0) & (ag.memory.sent < 0)).sum()))
        own = {name: getattr(state, name) for name in ('x', 'y', 'vx', 'vy')}
        fixed = (state.length, state.width, state.desired_speed, state.vehicle_id)
        adversarial = (rng.uniform(s.ux_min, s.ux_max, n), rng.uniform(-s.uy_max, s.uy_max, n))
        for nominal in (None, adversarial):
            want = ag.receivers.commands(whole, k, own, *fixed, ring.order, nominal)
            got = ag.receivers.commands(ag.memory, k, own, *fixed, nominal=nominal,
                                        index=(state.x, ring))
            for name, a, b in zip(('fx', 'fy', 'changed', 'fallbacks'), want, got):
                assert np.array_equal(a, b), f'step {k}: {name}: {np.flatnonzero(a != b)}'
            if nominal is None:
                cmd = engine.applied(want[0], want[1])
        state = engine.step(state, cmd, sc)
        ring = RingOrder.of(state.x, ring)
    assert ag.memory.horizon is None or ag.memory.horizon < 160


def test_with_passing_the_batch_engine_gives_every_receiver_its_whole_view():
    """Passing scans beyond what a local view holds (across the road's width ahead, and
    behind for followers that could not stop), so with ``+passing`` the batch engine's
    receivers take their whole views: the commands of a CAV node (receivers_kernel, a
    host's own memory), bit for bit, at every step of a flowing and passing ring."""
    sc = load_scenario('nominal_nudging', 'authors2019+passing',
                       radio=dict(loss=0.3, latency=1))
    n, seed = 100, 1
    state = engine.init(sc, n, seed)
    batch = engine.AgedStrategy(sc, n, seed)
    host = engine.AgedStrategy(sc, n, seed)
    moved = 0
    for k in range(300):
        cmd = batch(state)
        delivery = host.channel.transmit(k, state)
        if delivery is not None:
            host.memory.receive(delivery, delivery.mask)
        host.memory.record_own(k, state.x)
        own = {name: getattr(state, name) for name in ('x', 'y', 'vx', 'vy')}
        fx, fy, _, _ = host.receivers.commands(host.memory, k, own, state.length,
                                               state.width, state.desired_speed,
                                               state.vehicle_id)
        assert np.array_equal(cmd.fx, fx) and np.array_equal(cmd.fy, fy), f'step {k}'
        moved += int((np.abs(state.vy) > sc.strategy.passing_commit).sum())
        state = engine.step(state, engine.applied(cmd.fx, cmd.fy), sc)
    assert moved > 0        # vehicles did move out to pass


def test_the_memory_keeps_every_beacon_it_may_use():
    """Against a memory of plain copies: every entry a receiver may still use holds the
    beacon and the receiver's own x of its sending step, with a horizon or without one."""
    sc = _scenario(loss=0.5, latency=1, range_m=100.0)
    n = 30
    state = engine.init(sc, n, 2)
    ch = Channel(sc.radio, sc.strategy, sc.road, n, 2)
    steps = horizon(sc.radio, sc.strategy, sc.road, sc.measurement.time_step)
    memories = [Memory(np.arange(n), n, sc.radio, steps), Memory(np.arange(n), n, sc.radio)]
    copies = {name: np.zeros((n, n)) for name in ('x', 'y', 'vx', 'vy', 'own_then')}
    sent = np.full((n, n), -1)
    rng = np.random.default_rng(0)
    for k in range(3 * steps):
        d = ch.transmit(k, state)
        if d is not None:
            new = d.mask & (d.sent > sent)
            sent[new] = d.sent
            for name in ('x', 'y', 'vx', 'vy'):
                copies[name][new] = np.broadcast_to(getattr(d, name), (n, n))[new]
            copies['own_then'][new] = np.broadcast_to(d.x[:, None], (n, n))[new]
            for m in memories:
                m.receive(d, d.mask)
        for m in memories:
            m.record_own(k, state.x)
            kept = m.sent >= 0
            assert np.array_equal(m.sent[kept], sent[kept])
            for name, want in copies.items():
                assert np.array_equal(getattr(m, name)[kept], want[kept])
        # entries dropped beyond the horizon: older than it, never usable again
        dropped = (memories[0].sent < 0) & (sent >= 0)
        assert np.all(k - sent[dropped] > steps)
        state = state.replace(x=(state.x + rng.uniform(0.0, 6.0, n)) % sc.road.length)
    assert memories[0].frames.shape[0] > 2 * steps          # slots enough, never grown
    assert (memories[1].sent == sent).all() and dropped.any()


@pytest.mark.parametrize('radio', [dict(loss=0.5), dict(loss=0.5, latency=2, range_m=50.0),
                                   dict(loss=0.5, loss_model='gilbert_elliott', burst=8.0)])
def test_half_the_beacons_lost_no_overlap_and_the_invariant_holds(radio):
    sc = _scenario(**radio)
    for n, seed in ((150, 1), (300, 2)):
        r = engine.run(sc, n, seed, steps=400)
        assert (r.crashes, r.road_exits, r.unsafe_pairs, r.blind_pairs) == (0, 0, 0, 0)
        assert r.fallbacks > 0          # the radio did bite


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 10_000), n=st.integers(20, 90),
       loss=st.sampled_from([0.3, 0.5, 0.8]), latency=st.integers(0, 3),
       range_m=st.sampled_from([30.0, 60.0, None]))
def test_random_commands_through_the_aged_filter_never_overlap(seed, n, loss, latency,
                                                              range_m):
    """Closed loop: adversarial nominal commands (uniform in the technical range) on a lossy,
    late, short radio; the true state stays pairwise L or Y, on the road, without overlap."""
    sc = _scenario(loss=loss, latency=latency, range_m=range_m)
    s, t = sc.strategy, sc.measurement.time_step
    state = engine.init(sc, n, seed)
    ag = engine.AgedStrategy(sc, n, seed)
    rng = np.random.default_rng(seed)
    monitor = engine.SafetyMonitor(sc.road.length, sc.road.width)
    for k in range(80):
        delivery = ag.channel.transmit(k, state)
        if delivery is not None:
            ag.memory.receive(delivery, delivery.mask)
        ag.memory.record_own(k, state.x)
        own = {name: getattr(state, name) for name in ('x', 'y', 'vx', 'vy')}
        nominal = (rng.uniform(s.ux_min, s.ux_max, n), rng.uniform(-s.uy_max, s.uy_max, n))
        fx, fy, _, _ = ag.receivers.commands(ag.memory, k, own, state.length, state.width,
                                             state.desired_speed, state.vehicle_id,
                                             nominal=nominal)
        assert np.all(fx >= s.ux_min - 1e-12) and np.all(fx <= s.ux_max + 1e-12)
        assert np.all(np.abs(fy) <= s.uy_max + 1e-12)
        cmd = engine.applied(np.maximum(fx, -state.vx / t), fy)
        assert int(ag.check(state).unsafe_pairs.sum()) == 0
        state = engine.step(state, cmd, sc)
        monitor.observe(state)
    assert (monitor.crashes, monitor.road_exits) == (0, 0)


def test_an_old_beacon_stays_usable_while_its_sender_cannot_have_left_the_range():
    from tf_core.radio.channel import USABLE, entry_status
    L, R, a, b, t = 1000.0, 100.0, 2.0, 4.5, 0.2

    def valid(sent, x, vx, own_then, own_now, own_vx=20.0, k=50, latency=0, anchor=40):
        return entry_status(sent, x, vx, own_then, own_now, own_vx, k, latency, anchor, R, L,
                            a, b, t) == USABLE

    assert not valid(-1, 0.0, 0.0, 0.0, 0.0)                     # never heard
    assert valid(45, 900.0, 30.0, 0.0, 0.0)                      # inside the window
    # 10 steps old (5 before the window), 10 m ahead at 20 m/s: 2 s, at most 44 m on
    assert valid(30, 510.0, 20.0, 500.0, 530.0, k=40, anchor=35)
    # 90 m ahead at 30 m/s: it may have left the range ahead
    assert not valid(30, 590.0, 30.0, 500.0, 530.0, k=40, anchor=35)
    # the receiver drove 120 m away from a sender just behind it: it may have left behind
    assert not valid(30, 495.0, 0.0, 500.0, 620.0, k=40, anchor=35)
    # so old that the receiver may have gone round the ring: its advance is unknown
    assert not valid(0, 501.0, 0.0, 500.0, 500.0, own_vx=30.0, k=5000, anchor=4990)
    # a range of half the ring covers every vehicle
    assert entry_status(0, 0.0, 0.0, 0.0, 0.0, 0.0, 9, 0, 5, 500.0, L, a, b, t) == USABLE


@settings(max_examples=300, deadline=None)
@given(st.floats(0.0, 999.0), st.floats(0.0, 35.0), st.floats(0.0, 999.0),
       st.lists(st.floats(0.0, 35.0), min_size=2, max_size=60), st.integers(0, 2),
       st.integers(1, 8))
def test_an_entry_gone_is_unusable_at_every_later_step(beacon_x, beacon_vx, own_then,
                                                       own_speeds, latency, hold):
    """entry_status's GONE (the local views drop such an entry): along any later path of
    the receiver (positions advancing at v_x >= 0, as eq. (13) keeps them), the entry is
    never usable again."""
    from tf_core.radio.channel import GONE, USABLE, entry_status
    L, R, a, b, t = 1000.0, 100.0, 2.0, 4.5, 0.25
    sent, own, gone = 0, own_then, False
    for k, v in enumerate(own_speeds, start=1):
        own = (own + v * t) % L
        status = entry_status(sent, beacon_x, beacon_vx, own_then, own, v, k, latency,
                              max(0, k - latency - hold + 1), R, L, a, b, t)
        assert not (gone and status == USABLE), f'step {k}: usable after gone'
        gone = gone or status == GONE
