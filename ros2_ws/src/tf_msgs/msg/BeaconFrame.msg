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
