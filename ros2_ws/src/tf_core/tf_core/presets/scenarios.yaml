# Scenario presets of the experiment (paper Section 4.G, SPEC's table).
# Each entry overrides the defaults of tf_core.params (groups: strategy, road, placement,
# measurement). Family "paper" follows SPEC, including the authors' per-scenario c_x_ca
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
