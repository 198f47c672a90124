"""Parameters are declared once and validated: a one-line error naming the parameter and
the accepted range, raised in the constructor (before any spinning)."""

from __future__ import annotations

import pytest
from rclpy.parameter import Parameter

from tf_metrics.metrics_node import MetricsNode
from tf_vehicle.vehicle_host import VehicleHost
from tf_vehicle.vehicle_node import CavNode, _name_from_args, cav_name
from tf_common.node_params import NodeParameterError, undeclared_overrides
from tf_world.world_node import WorldNode

pytestmark = pytest.mark.nodes


def build(cls, ctx, **kw):
    return cls(context=ctx, parameter_overrides=[Parameter(k, value=v) for k, v in kw.items()])


@pytest.mark.parametrize('kw, message', [
    ({'scenario': 'nope'}, "scenario='nope' is invalid: accepted are no_nudging, "
                           "moderate_nudging, nominal_nudging, nominal_widened"),
    ({'family': 'x'}, "family='x' is invalid: accepted are "),
    ({'vehicles': 0}, 'vehicles=0 is invalid: accepted range is an integer >= 1'),
    ({'vehicles': 5000}, 'vehicles=5000 is invalid: accepted range is [1, '),
    ({'vehicles': 'ten'}, "vehicles='ten' is invalid: accepted range is an integer >= 1"),
    ({'seed': -1}, 'seed=-1 is invalid'),
    ({'steps': 100, 'window': 200}, 'window=200 is invalid: accepted range is [0, steps=100]'),
    ({'step_timeout_s': 0.0}, 'step_timeout_s=0.0 is invalid: accepted range is > 0 s'),
    ({'fallback': 'stop'}, "fallback='stop' is invalid: accepted range is one of brake, coast"),
    ({'v2v_reliability': 'tcp'}, "v2v_reliability='tcp' is invalid"),
    ({'safety': 'on'}, "safety='on' is invalid: accepted range is one of none, layer, filter"),
    ({'v2v_loss': 1.0}, 'v2v_loss=1.0 is invalid: accepted range is [0, 1)'),
    ({'v2v_loss': 'much'}, "v2v_loss='much' is invalid: accepted range is [0, 1)"),
    ({'v2v_range': -1.0}, 'v2v_range=-1.0 is invalid: accepted range is a ring distance > 0 m, '
                          'or 0 = Delta'),
    ({'v2v_latency': -2}, 'v2v_latency=-2 is invalid: accepted range is an integer >= 0'),
    ({'v2v_loss_model': 'x'}, "v2v_loss_model='x' is invalid: accepted range is one of "
                              'bernoulli, gilbert_elliott'),
    ({'v2v_burst': 0.0}, 'v2v_burst=0.0 is invalid: accepted range is >= 1 (steps)'),
    ({'v2v_hold': -3}, 'v2v_hold=-3 is invalid: accepted range is an integer >= 1 (steps), or '
                       '0 = the default'),
    ({'safety': 'layer', 'v2v_latency': 1}, "safety='layer' is invalid: accepted range is none "
                                            'or filter with an imperfect radio'),
    ({'cav_share': 1.5}, 'cav_share=1.5 is invalid: accepted range is [0, 1]'),
    ({'truck_share': 1.0}, 'truck_share=1.0 is invalid: accepted range is [0, 1)'),
    ({'cav_share': 0.5, 'v2v_loss': 0.1}, 'cav_share=0.5 is invalid: accepted '),
    ({'vehicles': 10, 'cav_share': 0.5, 'emergency': 9},
     'emergency=9 is invalid: accepted range is [0, '),
])
def test_world_parameters(ros_context, kw, message):
    with pytest.raises(NodeParameterError) as err:
        build(WorldNode, ros_context, **kw)
    assert message in str(err.value) and '\n' not in str(err.value)


def test_world_accepts_an_integer_literal_for_a_float_parameter(ros_context):
    node = build(WorldNode, ros_context, vehicles=5, step_timeout_s=3)
    assert node.lock.policy.step_timeout_s == 3.0
    node.destroy_node()


@pytest.mark.parametrize('kw, message', [
    ({}, 'no vehicles given: accepted are first_id and count (e.g. --ros-args -p '
         'first_id:=0 -p count:=75) or vehicle_ids'),
    ({'count': 0}, 'count=0 is invalid: accepted range is an integer in [1, 4294967296]'),
    ({'count': 3, 'vehicle_ids': [1, 2]}, 'count=3 is invalid: accepted range is 0 when '
                                          'vehicle_ids is given'),
    ({'vehicle_ids': [4, 4]}, 'vehicle_ids=[4, 4] is invalid: accepted range is distinct ids'),
    ({'vehicle_ids': [-1]}, 'vehicle_ids=[-1] is invalid'),
    ({'count': 2, 'scenario': 'nope'}, "scenario='nope' is invalid"),
    ({'count': 2, 'cav_share': 0.5}, 'vehicles=0 is invalid with cav_share=0.5: accepted '
                                     "range is the world's n"),
    ({'count': 20, 'cav_share': 0.5, 'vehicles': 10}, 'vehicles=10 is invalid: accepted '
                                                      "range is more than the host's largest"),
    ({'count': 20, 'cav_share': 0.0, 'vehicles': 20}, 'the ids 0..19 are all human drivers'),
])
def test_vehicle_host_parameters(ros_context, kw, message):
    with pytest.raises(NodeParameterError, match=None) as err:
        build(VehicleHost, ros_context, **kw)
    assert message in str(err.value)


def test_a_host_skips_the_human_drivers_of_its_block(ros_context):
    """The world's n and seed say who is human (tf_core.sim.kinds, as the world draws it):
    the host makes CAV nodes for the others only."""
    from tf_core.model.kernel import HUMAN
    from tf_core.params import load_scenario
    from tf_core.sim import kinds
    host = build(VehicleHost, ros_context, first_id=10, count=10, vehicles=30, seed=4,
                 cav_share=0.5)
    human = kinds.kinds(load_scenario('nominal_nudging', 'paper',
                                      traffic={'cav_share': 0.5}), 30, 4) == HUMAN
    want = [v for v in range(10, 20) if not human[v]]
    assert 0 < len(want) < 10 and host.ids == want
    assert [c.get_name() for c in host.cavs] == [cav_name(v) for v in want]
    host.destroy_node()


def test_the_radio_parameters_make_the_scenario_s_radio(ros_context):
    world = build(WorldNode, ros_context, vehicles=5, v2v_range=80, v2v_loss=0.2,
                  v2v_latency=2, v2v_loss_model='gilbert_elliott', v2v_burst=3, v2v_hold=9)
    r = world.scenario.radio
    assert (r.range_m, r.loss, r.latency, r.loss_model, r.burst, r.hold) == (
        80.0, 0.2, 2, 'gilbert_elliott', 3.0, 9)
    assert world.channel is not None
    assert world.radio_text == ('range_m=80 loss=0.2 latency=2 loss_model=gilbert_elliott '
                                'burst=3 hold=9')
    world.destroy_node()
    host = build(VehicleHost, ros_context, count=2, v2v_loss=0.2, v2v_latency=2)
    assert host.evaluator.aged is not None and host.cavs[0].scenario.radio.loss == 0.2
    assert host.cavs[1].get_parameter('v2v_latency').value == 2
    host.destroy_node()


def test_the_default_radio_is_perfect_and_the_scenario_unchanged(ros_context):
    from tf_core.params import load_scenario
    world = build(WorldNode, ros_context, vehicles=5, steps=10)
    assert world.channel is None and world.radio_text == 'perfect'
    assert world.scenario == load_scenario('nominal_nudging',
                                           measurement={'steps': 10, 'window': 10})
    world.destroy_node()
    # a range beyond Delta without loss or latency is a perfect radio too
    world = build(WorldNode, ros_context, vehicles=5, v2v_range=499.0)    # Delta < L/2
    assert world.channel is None and world.radio_text == 'perfect'
    world.destroy_node()
    host = build(VehicleHost, ros_context, count=2)
    assert host.evaluator.aged is None
    host.destroy_node()


def test_vehicle_host_builds_named_lean_cav_nodes(ros_context):
    host = build(VehicleHost, ros_context, vehicle_ids=[7, 3])
    assert [c.get_name() for c in host.cavs] == ['cav_003', 'cav_007']
    assert [c.vehicle_id for c in host.cavs] == [3, 7]
    assert host.evaluator is host.cavs[0].evaluator is host.cavs[1].evaluator
    assert not host.cavs[0].has_parameter('first_id')       # the host's only
    host.destroy_node()


def test_cav_parameters_and_name(ros_context):
    with pytest.raises(NodeParameterError, match=r'parameter vehicle_id is required: give it '
                                                 r'with --ros-args -p vehicle_id:=VALUE'):
        build(CavNode, ros_context)
    with pytest.raises(NodeParameterError, match=r'parameter vehicle_id is required: .*'
                                                 r'\]\); given instead: vehicel_id \(misspelt'):
        build(CavNode, ros_context, vehicel_id=1)
    with pytest.raises(NodeParameterError, match=r'vehicle_id=-1 is invalid: accepted range '
                                                 r'is an integer in \[0, 4294967295\]'):
        build(CavNode, ros_context, vehicle_id=-1)
    assert _name_from_args(['x', '--ros-args', '-p', 'vehicle_id:=7']) == 'cav_007'
    assert _name_from_args(['x', '--ros-args', '-p', 'vehicle_id:=oops']) == 'cav'


def test_metrics_parameters(ros_context, tmp_path):
    with pytest.raises(NodeParameterError, match='publish_every=0 is invalid'):
        build(MetricsNode, ros_context, publish_every=0)
    with pytest.raises(NodeParameterError, match="result='/nonexistent/dir/r.csv' is invalid"):
        build(MetricsNode, ros_context, result='/nonexistent/dir/r.csv')


def test_a_misspelt_override_is_named_with_the_accepted_names(ros_context):
    node = build(WorldNode, ros_context, vehicels=3, vehicles=4)
    unknown, declared = undeclared_overrides(node)
    assert unknown == ['vehicels']
    assert {'vehicles', 'scenario', 'family', 'required_state_readers'} <= set(declared)
    node.destroy_node()
