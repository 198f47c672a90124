"""Topic names of the TrafficFluid runtime and their types (fixed: other packages and tools
build on them). Pure Python: the bag tools import it without rclpy."""

# world -> vehicles: the V2V channel, all beacons of one step in one BeaconFrame.
BEACONS = '/trafficfluid/v2v/beacons'
# vehicles -> world: one AccelCommand per vehicle and step.
COMMANDS = '/trafficfluid/vehicles/commands'
# world -> metrics/recorders: one WorldState per step, step 0 included.
WORLD_STATE = '/trafficfluid/world/state'
# world -> vehicles and observers, reliable: the run's control signals (its end).
RUN_EVENTS = '/trafficfluid/world/events'
# world -> anyone, reliable, open roads only: the vehicles that entered and left in a step.
ENTRY_EXIT = '/trafficfluid/world/entry_exit'
# a CAV started by hand -> world, a service (tf_msgs/srv/RequestEntry), open roads only:
# let it into a boundary's queue.
REQUEST_ENTRY = '/trafficfluid/world/request_entry'
# metrics node -> anyone: flow, density, speed over the window.
METRICS = '/trafficfluid/metrics'
# markers node -> RViz2/Foxglove: the road and the vehicles as a MarkerArray.
MARKERS = '/trafficfluid/markers'
# world -> everyone: simulation time (rosgraph_msgs/Clock), t = step x time_step.
CLOCK = '/clock'

# Every topic of a run and its type (rosbag2 spelling: pkg/msg/Type).
TOPIC_TYPES: dict[str, str] = {
    BEACONS: 'tf_msgs/msg/BeaconFrame',
    COMMANDS: 'tf_msgs/msg/AccelCommand',
    WORLD_STATE: 'tf_msgs/msg/WorldState',
    RUN_EVENTS: 'tf_msgs/msg/RunEvent',
    ENTRY_EXIT: 'tf_msgs/msg/EntryExit',
    METRICS: 'tf_msgs/msg/Metrics',
    MARKERS: 'visualization_msgs/msg/MarkerArray',
    CLOCK: 'rosgraph_msgs/msg/Clock',
}
RUN_TOPICS: tuple[str, ...] = tuple(TOPIC_TYPES)
