# Traffic metrics over a window of simulation steps, computed from WorldState.

# stamp: simulation time of the last step of the window; frame_id: "ring".
std_msgs/Header header
# Last simulation step of the window (step index).
uint64 step
# Density (vehicles per km of road), mean over the window.
float64 density_veh_km
# Flow from detector crossings over the window (vehicles per hour).
float64 flow_veh_h
# Space-mean flow: density x mean speed (vehicles per hour).
float64 space_mean_flow_veh_h
# Mean longitudinal speed of the live vehicles over the window (m/s).
float64 mean_speed_m_s
# Number of simulation steps in the window (steps).
uint64 window_steps
# Vehicles that crossed the detector during the window (count).
uint64 detector_crossings
# Position of the virtual detector along the ring (m).
float64 detector_x
# Collisions, cumulative since step 0 (count).
uint64 crashes
# Road exits, cumulative since step 0 (count).
uint64 road_exits
# Steps of the window that the metrics node did not receive (steps).
uint64 gap_steps
# True when the window is full and no step is missing (gap_steps == 0).
bool complete
