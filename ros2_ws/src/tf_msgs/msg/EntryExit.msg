# The vehicles that entered and left an open road in one step (docs/roads.md), and the
# boundaries' point queues after it, published by the world on the reliable
# /trafficfluid/world/entry_exit for every step with an entry, an exit or a queue that
# changed (none on a ring). The entered arrays have one entry per entered vehicle, in order
# of vehicle_id; their place is where the vehicle entered, at the end of step `step`.

# stamp: simulation time of the step; frame_id: "ring".
std_msgs/Header header
# Simulation step index (count of steps since step 0): the state after this step is the
# first with the entered vehicles and the first without those that left.
uint64 step

# Vehicle identifier (unitless) of each entered vehicle, ascending.
uint32[] entered_id
# The boundary it entered at (text): "upstream" or the on-ramp's name ("ramp1", ...).
string[] entered_at
# Longitudinal position of the vehicle centre (m), on the road's x axis.
float64[] x
# Lateral position of the vehicle centre (m), 0 = right edge of the road.
float64[] y
# Longitudinal speed at entry (m/s).
float64[] vx
# Vehicle length (m): its class.
float64[] length
# Vehicle width (m).
float64[] width
# Desired (free-flow) speed of the vehicle (m/s).
float64[] desired_speed
# Who drives it (text): the sender of a CAV started by hand that asked to enter
# (tf_msgs/srv/RequestEntry), or "" for a vehicle of the demand (a host's pool drives it).
string[] driver

# Vehicle identifier (unitless) of each vehicle that left at the road's end, ascending.
uint32[] left_id
# Its longitudinal position at the end of the step (m, >= the road's length): where the
# step took it, which the measurement of the step counts (tf_metrics/road_replay.py).
float64[] left_x

# The boundaries (text): "upstream", then the on-ramps ("ramp1", ...), in that order.
string[] boundary
# Vehicles waiting in each boundary's point queue after this step (count, unitless).
uint32[] queued
