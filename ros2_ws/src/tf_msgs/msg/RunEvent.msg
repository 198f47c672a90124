# A control signal of the world, on a reliable topic (/trafficfluid/world/events): the end
# of a run. The V2V channel is best effort; a lost datagram must not leave a vehicle
# waiting for a frame that never comes.

# Values of event.
# The run completed: every step was integrated; vehicles exit 0.
uint8 EVENT_FINISHED=1
# The run failed (reason says why); vehicles exit 1.
uint8 EVENT_FAILED=2

# stamp: simulation time of the last integrated step; frame_id: "ring".
std_msgs/Header header
# One of EVENT_* (unitless).
uint8 event
# The last step the world integrated into (unitless).
uint64 step
# Why the run failed ('' when it finished).
string reason
