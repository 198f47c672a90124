"""Topic names of the TrafficFluid runtime (fixed: other packages and tools build on them)."""

# world -> vehicles: the V2V channel, all beacons of one step in one BeaconFrame.
BEACONS = '/trafficfluid/v2v/beacons'
# vehicles -> world: one AccelCommand per vehicle and step.
COMMANDS = '/trafficfluid/vehicles/commands'
# world -> metrics/recorders: one WorldState per step, step 0 included.
WORLD_STATE = '/trafficfluid/world/state'
# metrics node -> anyone: flow, density, speed over the window.
METRICS = '/trafficfluid/metrics'
# world -> everyone: simulation time (rosgraph_msgs/Clock), t = step x time_step.
CLOCK = '/clock'
