# Scenario presets of the experiment (paper Section 4.G).
# Each entry overrides the defaults of tf_core.params (groups: strategy, road, placement,
# measurement). Family "paper" follows the text, including the authors' per-scenario c_x_ca
# (3.0 without nudging, 5.0 with); family "common_cx" uses one c_x_ca = 5.0 for all four,
# so that the difference between the FDs is nudging (and width) alone.
families:
  paper:
    no_nudging:
      strategy: {gamma_x: 0.0, gamma_y: 0.0, n_ng: 0, n_rp: 6, c_x_ca: 3.0}
      road: {width: 10.2}
    moderate_nudging:
      strategy: {gamma_x: 0.45, gamma_y: 0.5, n_ng: 3, n_rp: 6, c_x_ca: 5.0}
      road: {width: 10.2}
    nominal_nudging:
      strategy: {gamma_x: 0.9, gamma_y: 1.0, n_ng: 3, n_rp: 6, c_x_ca: 5.0}
      road: {width: 10.2}
    nominal_widened:
      strategy: {gamma_x: 0.9, gamma_y: 1.0, n_ng: 3, n_rp: 6, c_x_ca: 5.0}
      road: {width: 11.9}
  common_cx:
    no_nudging:
      strategy: {gamma_x: 0.0, gamma_y: 0.0, n_ng: 0, n_rp: 6, c_x_ca: 5.0}
      road: {width: 10.2}
    moderate_nudging:
      strategy: {gamma_x: 0.45, gamma_y: 0.5, n_ng: 3, n_rp: 6, c_x_ca: 5.0}
      road: {width: 10.2}
    nominal_nudging:
      strategy: {gamma_x: 0.9, gamma_y: 1.0, n_ng: 3, n_rp: 6, c_x_ca: 5.0}
      road: {width: 10.2}
    nominal_widened:
      strategy: {gamma_x: 0.9, gamma_y: 1.0, n_ng: 3, n_rp: 6, c_x_ca: 5.0}
      road: {width: 11.9}
  # The experiment as the authors' 2019 code ran it (the flows of the published Fig. 3):
  # the text (family paper) with every difference below.
  authors2019:
    from: paper
    with: [omega, aura_margins, nudging_aura, leader_rule, leader_time_gap, beta, uy_max,
           road_bound, placement, desired_speed, classes, measurement]

# Every known difference between the authors' 2019 code and the text, as the overrides
# that turn the text's values into the code's, per scenario ('*': all four). The evidence
# for each is in docs/model.md ("The authors' 2019 code"). Variant families: 'F+D' is
# family F with difference (or modifier) D added; 'F-D_text' is F with D's fields set back
# to the text's values (those of family paper), e.g. authors2019-omega_text.
differences:
  omega:                # D_x uses max(0, v_i - 0.7 v_j): "safety level" 0.3 = 1 - omega
    '*': {strategy: {omega: 0.7}}
  aura_margins:         # flat half-length + 2.5 m; lateral ramp + 0.5 m, flat half-width + 0.5
    '*': {strategy: {aura_margin_x: 2.5, aura_margin_y: 0.5, aura_ramp_margin_y: 0.5}}
  nudging_aura:         # L_x from the nudged speed, D_x from the nudger's speed alone
    '*': {strategy: {nudging_aura: authors2019}}
  leader_rule:          # j* of eq. (11): the largest lambda, not the tightest zeta
    '*': {strategy: {leader_rule: largest_lambda}}
  leader_time_gap:      # eq. (12): v_hat = min(dx / 0.25 s, v_j - 0.1 m/s)
    '*': {strategy: {leader_time_gap: 0.25, leader_speed_margin: 0.1}}
  beta:                 # |v_y| <= 0.5 v_x
    '*': {strategy: {beta: 0.5}}
  uy_max:               # u_y^b = 1.8 m/s^2 in the configuration
    '*': {strategy: {uy_max: 1.8}}
  road_bound:           # eq. (10) with 1.05 v_y; the code's order of the lateral bounds
    '*': {strategy: {boundary_speed_factor: 1.05, bound_order: authors2019}}
  placement:            # round(W / 3.4) zones at 3.4 l + 0.5 + w/2, packed, 2 m buffers
    '*': {placement: {layout: authors2019, min_gap: 2.0, zone_edge_offset: 0.5}}
  desired_speed:        # ceil(25 + 10 ((l + 1) / 3)^2) + U[0, 2] m/s by zone
    '*': {placement: {desired_speed_rule: zone_quadratic, vd_spread: 2.0}}
  classes:              # Table 1's first five classes (the sixth is never drawn); each
    '*':                # width is the length over the code's aspect ratio (2.0 .. 2.6)
      placement:
        classes: [[3.20, 1.6], [3.90, 1.695652], [4.25, 1.770833], [4.55, 1.82],
                  [4.60, 1.769231]]
  measurement:          # crossings of steps 0.75 K + 1 .. K - 2: a window of 1498 at 5998
    '*': {measurement: {steps: 5998, window: 1498}}

# Not differences from the text, but comparisons made with them: 'F+common_cx' gives the
# no-nudging scenario the nudging scenarios' c_x^ca = 5.0.
modifiers:
  common_cx:
    no_nudging: {strategy: {c_x_ca: 5.0}}
  # The label of the published widened block, "Roadwid = 11.7" (three starting zones; its
  # row _a). The code's row _b, the paper's widened FD, is reproduced on the text's 11.9 m
  # (C's round(11.9 / 3.4) = 4 starting zones), the width of authors2019.
  widened_width:
    nominal_widened: {road: {width: 11.7}}
  # The safety-aware strategy (ours, docs/safety.md): eq. (12)'s target speed from the
  # safe distance of the safety filter instead of a time gap.
  safe_following:
    '*': {strategy: {eq12_speed: safe_distance}}
  # Passing (ours, docs/model.md "Passing"): a lateral target that seeks the free space
  # ahead, repulsion along x only within a vehicle's band, the creep of eq. (14).
  passing:
    '*': {strategy: {passing: true}}
  # No CAV makes way for an emergency vehicle (docs/mixed_traffic.md): its travel time with
  # nudging alone.
  no_yield:
    '*': {strategy: {yield_range: 0.0}}

# Open motorways (docs/roads.md): each takes the strategy and the vehicles (class mix and
# desired speeds of 4.G) of the ring scenario `strategy_of` of a family (`family` unless
# another is named: python -m tf_core.run --scenario motorway_onramp --family F), and adds
# the road (kind open: vehicles enter at x = 0, leave at x = L), the demand at its
# boundaries (veh/h, [t s, q] points) and the measurement. 4 km of 10.2 m; the upstream
# 2 km feed the bottleneck, the detectors stand every 250 m.
roads:
  motorway_onramp:          # an on-ramp: a 300 m merge zone of 3.4 m on the right edge
    family: authors2019+passing
    strategy_of: nominal_nudging
    road:
      kind: open
      length: 4000.0
      width: 10.2
      on_ramps: [{x0: 2000.0, x1: 2300.0, width: 3.4, taper: 50.0, speed: 25.0}]
    demand: {upstream: [[0, 7000]], ramps: [[[0, 1500]]]}
    measurement: {steps: 4500}
    detectors: {spacing: 250.0, interval: 60.0, cell: 100.0}
  motorway_onramp_widened:  # the same, the road 1.7 m wider over the merge zone (tapers)
    family: authors2019+passing
    strategy_of: nominal_nudging
    road:
      kind: open
      length: 4000.0
      width: 10.2
      profile: [[0, 10.2], [1900, 10.2], [2000, 11.9], [2400, 11.9], [2500, 10.2]]
      on_ramps: [{x0: 2000.0, x1: 2300.0, width: 3.4, taper: 50.0, speed: 25.0}]
    demand: {upstream: [[0, 7000]], ramps: [[[0, 1500]]]}
    measurement: {steps: 4500}
    detectors: {spacing: 250.0, interval: 60.0, cell: 100.0}
  motorway_lanedrop:        # 10.2 m to 6.8 m (three lanes' width to two) over a 150 m taper
    family: authors2019+passing
    strategy_of: nominal_nudging
    road:
      kind: open
      length: 4000.0
      width: 10.2
      profile: [[0, 10.2], [2000, 10.2], [2150, 6.8]]
    demand: {upstream: [[0, 7000]]}
    measurement: {steps: 4500}
    detectors: {spacing: 250.0, interval: 60.0, cell: 100.0}
