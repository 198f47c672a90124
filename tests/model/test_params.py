"""Parameter validation (params.py): every bad value raises ParameterError naming it."""

from __future__ import annotations

import pytest

from tf_core.params import (Measurement, ParameterError, Placement, Road, Scenario, Strategy,
                            load_scenario, scenario_names)

PAPER = ['no_nudging', 'moderate_nudging', 'nominal_nudging', 'nominal_widened']


def test_preset_names():
    assert scenario_names('paper') == PAPER
    assert scenario_names('common_cx') == PAPER


@pytest.mark.parametrize('name, gx, gy, n_ng, width', [
    ('no_nudging', 0.0, 0.0, 0, 10.2),
    ('moderate_nudging', 0.45, 0.5, 3, 10.2),
    ('nominal_nudging', 0.9, 1.0, 3, 10.2),
    ('nominal_widened', 0.9, 1.0, 3, 11.9),
])
def test_presets_follow_the_spec_table(name, gx, gy, n_ng, width):
    s = load_scenario(name)
    st = s.strategy
    assert (st.gamma_x, st.gamma_y, st.n_ng, st.n_rp, s.road.width) == (gx, gy, n_ng, 6, width)
    assert (st.time_gap_x, st.time_gap_y, st.ux_min, st.ux_max, st.uy_max) == \
        (0.65, 0.25, -4.5, 2.0, 1.5)
    assert (st.omega, st.eta, st.alpha, st.beta) == (0.3, 0.25, 0.2, 0.3)
    assert s.measurement.time_step == 0.2 and s.road.length == 1000.0
    assert st.c_x_ca == (3.0 if name == 'no_nudging' else 5.0)
    assert load_scenario(name, 'common_cx').strategy.c_x_ca == 5.0


@pytest.mark.parametrize('make, named', [
    (lambda: Road(width=-1.0), 'road.width'),
    (lambda: Road(width=0.0), 'road.width'),
    (lambda: Road(length=-5.0), 'road.length'),
    (lambda: Placement(classes=((4.0, -1.8),)), 'placement.classes[0].width'),
    (lambda: Placement(classes=((4.0, 1.8), (-4.0, 1.8))), 'placement.classes[1].length'),
    (lambda: Placement(zone_width=-3.4), 'placement.zone_width'),
    (lambda: Placement(jitter=-0.1), 'placement.jitter'),
    (lambda: Measurement(time_step=0.0), 'measurement.time_step'),
    (lambda: Measurement(time_step=-0.2), 'measurement.time_step'),
    (lambda: Measurement(steps=100, window=101), 'measurement.window'),
    (lambda: Measurement(steps=0), 'measurement.steps'),
    (lambda: Strategy(gamma_x=1.5), 'strategy.gamma_x'),
    (lambda: Strategy(c_x_ca=0.0), 'strategy.c_x_ca'),
    (lambda: Strategy(ux_min=1.0), 'strategy.ux_min'),
    (lambda: Strategy(n_rp=-1), 'strategy.n_rp'),
    (lambda: Strategy(beta=0.0), 'strategy.beta'),
    (lambda: Strategy(interaction_range=0.0), 'strategy.interaction_range'),
    (lambda: Scenario('x', strategy=Strategy(interaction_range=500.0)),
     'strategy.interaction_range'),
    (lambda: Scenario('x', road=Road(width=1.5)), 'road.width'),
])
def test_bad_values_name_the_parameter(make, named):
    with pytest.raises(ParameterError) as err:
        make()
    assert named in str(err.value)
    assert err.value.name == named       # for a caller that reports it under its own name


@pytest.mark.parametrize('overrides, named', [
    (dict(road={'width': -10.2}), 'road.width'),
    (dict(placement={'classes': [[4.0, -1.8]]}), 'placement.classes[0].width'),
    (dict(measurement={'time_step': 0.0}), 'measurement.time_step'),
    (dict(measurement={'steps': 100, 'window': 200}), 'measurement.window'),
    (dict(measurement={'window': 6001}), 'measurement.window'),
    (dict(strategy={'interaction_range': 500.0}), 'strategy.interaction_range'),
    (dict(strategy={'interaction_range': 600.0}), 'strategy.interaction_range'),
    (dict(road={'length': 800.0}), 'strategy.interaction_range'),   # 450 >= 800 / 2
    (dict(strategy={'no_such_thing': 1}), 'strategy.no_such_thing'),
    (dict(road={'lenght': 900.0}), 'road.lenght'),
    (dict(gadgets={'x': 1}), 'gadgets'),
])
def test_bad_overrides_name_the_parameter(overrides, named):
    with pytest.raises(ParameterError) as err:
        load_scenario('nominal_nudging', **overrides)
    assert named in str(err.value)


def test_interaction_range_just_below_half_the_ring_is_accepted():
    s = load_scenario('nominal_nudging', strategy={'interaction_range': 499.9})
    assert s.strategy.interaction_range == 499.9


def test_unknown_scenario_and_family():
    with pytest.raises(ParameterError, match='no_such_scenario'):
        load_scenario('no_such_scenario')
    with pytest.raises(ParameterError, match='no_such_family'):
        load_scenario('no_nudging', family='no_such_family')


def test_parameter_error_is_a_value_error():
    assert issubclass(ParameterError, ValueError)
