# The V2V channel: the beacons of all vehicles for one simulation step, as a
# structure of arrays. All arrays have the same length (one entry per vehicle)
# and are sorted by vehicle_id.

# stamp: simulation time of the step; frame_id: "ring".
std_msgs/Header header
# Simulation step index (count of steps since step 0).
uint64 step
# Ring road length (m); x wraps around at this value.
float64 road_length
# Road width (m); y runs from 0 (right edge) to road_width (left edge).
float64 road_width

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

# The V2V radio (tf_core.radio.channel). x, y, vx, vy above are the true state of step `step`: with
# a perfect radio (the default) every vehicle acts on them, the same frame for all; with an
# imperfect one (loss, latency or a range below Delta) a vehicle reads only its own entry
# of them (its own sensors) and knows the others from the beacons its radio delivered.
# The step the beacons delivered at this step were sent at (steps); 0 when none.
uint64 beacon_step
# The beacons delivered at this step, sent at beacon_step, one entry per vehicle in the
# order of vehicle_id; empty when none is delivered this step or the radio is perfect.
# Longitudinal position (m), in [0, road_length).
float64[] beacon_x
# Lateral position (m), 0 = right edge of the road.
float64[] beacon_y
# Longitudinal speed (m/s).
float64[] beacon_vx
# Lateral speed (m/s), positive towards the left edge.
float64[] beacon_vy
# Who received which of these beacons (unitless bits): the (n, n) [receiver, sender] mask
# packed row by row as tf_core.radio.channel.pack does (ceil(n / 8) bytes per receiver, receivers
# and senders in the order of vehicle_id, most significant bit first); empty when the
# beacon arrays are.
uint8[] delivered

# Open roads (empty on a ring): the vehicle host pool that drives each vehicle, in the order
# of vehicle_id (unitless: the index of the host in the world's required_hosts). The world
# gives each entering vehicle the pool id % P of the P pools, or the next live one when that
# pool's host is lost (docs/ros2_runtime.md, "Open roads"); 255: a CAV started by hand
# drives it (EntryExit's driver).
uint8[] pool

# Mixed traffic (docs/mixed_traffic.md), in the order of vehicle_id; both empty when every
# vehicle is a CAV car. kind (unitless): who drives each vehicle, 0 a human driver (the world
# drives it; the CAVs perceive it with their own sensors, it sends no beacon), 1 a CAV, 2 an
# emergency vehicle (a CAV the others make way for): tf_core.model.kernel's HUMAN, CAV and
# EMERGENCY. truck (unitless): 1 for a truck, which brakes and accelerates within its own
# limits (tf_core.sim.kinds.limits), else 0.
uint8[] kind
uint8[] truck
