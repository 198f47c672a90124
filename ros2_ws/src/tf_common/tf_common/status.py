"""Status constants of the TrafficFluid runtime. Pure Python (no rclpy)."""

# Exit statuses of the TrafficFluid executables.
EXIT_OK = 0
EXIT_FAILURE = 1          # a runtime failure (missing vehicles, duplicate ids, no world, ...)
EXIT_BAD_PARAMETER = 2    # a parameter out of its accepted range (before spinning)

# WorldState.status values (as tf_msgs/msg/WorldState.msg defines them).
STATUS_LIVE, STATUS_FALLBACK, STATUS_REMOVED = 0, 1, 2

# RunEvent.event values (as tf_msgs/msg/RunEvent.msg defines them).
EVENT_FINISHED, EVENT_FAILED = 1, 2
