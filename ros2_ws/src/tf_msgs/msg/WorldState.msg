# The world's state after one simulation step, for metrics and recording. The
# per-vehicle arrays have the same length (one entry per vehicle, removed ones
# included with status STATUS_REMOVED) and are sorted by vehicle_id; the scenario's
# obstacles follow the vehicles (status STATUS_OBSTACLE).

# Values of status[].
# Vehicle is live and its own command was applied this step.
uint8 STATUS_LIVE=0
# Vehicle is live but ran on the fallback command this step (none, late or rejected).
uint8 STATUS_FALLBACK=1
# Vehicle has been removed (crash or road exit).
uint8 STATUS_REMOVED=2
# Vehicle has broken down (an incident of the scenario): the backup command was applied,
# whatever it sent; it brakes to a stop and stays.
uint8 STATUS_BROKEN_DOWN=3
# Not a vehicle: a stationary obstacle of the scenario (e.g. the lane-drop block), with no
# node; it takes the backup command every step. Flow, density and speed leave it out.
uint8 STATUS_OBSTACLE=4

# stamp: simulation time of the step; frame_id: "ring".
std_msgs/Header header
# Simulation step index (count of steps since step 0).
uint64 step
# Duration of one simulation step (s).
float64 time_step
# Ring road length (m); x wraps around at this value.
float64 road_length
# Road width (m); y runs from 0 (right edge) to road_width (left edge).
float64 road_width
# Scenario name (text, unitless).
string scenario
# Random seed of the run (unitless).
uint64 seed

# Vehicle identifier (unitless), unique per vehicle, ascending.
uint32[] vehicle_id
# Longitudinal position of the vehicle centre along the ring (m), in [0, road_length).
float64[] x
# Lateral position of the vehicle centre (m), 0 = right edge of the road.
float64[] y
# Longitudinal speed (m/s).
float64[] vx
# Lateral speed (m/s), positive towards the left edge.
float64[] vy
# Vehicle length (m).
float64[] length
# Vehicle width (m).
float64[] width
# Desired (free-flow) speed of the vehicle (m/s).
float64[] desired_speed
# Longitudinal acceleration applied in the step that led here (m/s^2); 0 at step 0.
float64[] ax
# Lateral acceleration applied in the step that led here (m/s^2); 0 at step 0.
float64[] ay
# Per-vehicle status this step (unitless): one of the STATUS_* constants above.
uint8[] status

# Counters, cumulative since step 0 (counts, unitless).
# Collisions between vehicles.
uint64 crashes
# Vehicles that left the road laterally (y outside [0, road_width]).
uint64 road_exits
# Commands replaced by the fallback command.
uint64 fallback_commands
# Commands received but rejected (e.g. unknown vehicle, non-finite values).
uint64 rejected_commands
# Commands that arrived after their step had been computed.
uint64 late_commands

# Commands rejected, by reason (counts, cumulative; each also counts in rejected_commands).
# For a step ahead of the one being computed.
uint64 rejected_wrong_step
# A second command for the same vehicle and step.
uint64 rejected_duplicate
# NaN or infinite ax or ay.
uint64 rejected_non_finite
# A vehicle_id the world does not simulate.
uint64 rejected_unknown_vehicle
# BeaconFrames re-sent after a step timeout (count, cumulative; startup repeats excluded).
uint64 frame_resends
# The CAVs' safety filters, over the commands applied (fallbacks excluded; counts,
# cumulative): commands the filter changed, and unsafe pairs found (AccelCommand).
uint64 filter_changed_commands
uint64 unsafe_pairs

# The run's settings, so that a metrics node measures exactly as the batch engine.
# Preset family of the scenario (text, unitless).
string family
# What keeps the vehicles apart on top of the strategy (text): none, layer or filter.
string safety
# K: the step at which the run ends (steps).
uint64 steps
# Flow window: the last `window` steps of the run are measured (steps).
uint64 window
# Position of the virtual detector along the ring (m).
float64 detector_x
# The V2V radio of the run (text): 'perfect', or its range (m), loss, latency (steps),
# loss model, mean burst (steps) and hold H (steps), e.g.
# 'range_m=100 loss=0.3 latency=1 loss_model=gilbert_elliott burst=4 hold=20'.
string radio

# Mixed traffic (docs/mixed_traffic.md), in the order of vehicle_id; both empty when every
# vehicle is a CAV car. kind (unitless): who drives each vehicle, 0 a human driver (the world
# drives it; the CAVs perceive it with their own sensors, it sends no beacon), 1 a CAV, 2 an
# emergency vehicle (a CAV the others make way for): tf_core.model.kernel's HUMAN, CAV and
# EMERGENCY. truck (unitless): 1 for a truck, which brakes and accelerates within its own
# limits (tf_core.sim.kinds.limits), else 0.
uint8[] kind
uint8[] truck
