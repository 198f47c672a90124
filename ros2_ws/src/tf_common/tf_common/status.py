"""Status constants of the TrafficFluid runtime. Pure Python (no rclpy)."""

import numpy as np

# Exit statuses of the TrafficFluid executables (tf_common.run_end: which end gives which).
EXIT_OK = 0
EXIT_FAILURE = 1          # a runtime failure (missing vehicles, duplicate ids, no world, ...)
EXIT_BAD_PARAMETER = 2    # a parameter out of its accepted range (before spinning)
EXIT_STOPPED = 3          # the world was stopped by a signal before step K: the run is cut
                          # short (the metrics node's row is partial), no node failed
EXIT_RUN_FAILED = 4       # the world failed the run (RunEvent FAILED; its log says why): this
                          # node did not fail, it ended with the run
EXIT_SIGNAL_BASE = 128    # this process was stopped by signal N: 128 + N, as a shell reports


def exit_on_signal(signum: int) -> int:
    """The exit status of a node stopped by signal ``signum`` (130 for SIGINT)."""
    return EXIT_SIGNAL_BASE + int(signum)


# WorldState.status values (as tf_msgs/msg/WorldState.msg defines them).
STATUS_LIVE, STATUS_FALLBACK, STATUS_REMOVED = 0, 1, 2
STATUS_BROKEN_DOWN, STATUS_OBSTACLE = 3, 4


def traffic(state) -> np.ndarray:
    """(m,) bool: the entries of ``state`` (a WorldState, a bag_io.WorldFrame: anything with
    arrays vehicle_id and status) that are vehicles, not obstacles (STATUS_OBSTACLE); all
    of them when the status is missing or not one per entry. Flow, density and speed count
    these, as the batch engine counts its n vehicles and not the obstacles after them."""
    m = len(state.vehicle_id)
    status = getattr(state, 'status', b'')
    if isinstance(status, (bytes, bytearray)):
        status = np.frombuffer(status, dtype=np.uint8)
    status = np.asarray(status)
    if status.shape != (m,):
        return np.ones(m, dtype=bool)
    return status != STATUS_OBSTACLE


def world_status(n: int, size: int, fell: np.ndarray | None = None,
                 stopped: np.ndarray | None = None) -> np.ndarray:
    """(size,) uint8: the WorldState status of a state whose first n entries are the
    vehicles and the rest obstacles (STATUS_OBSTACLE): of the vehicles, STATUS_BROKEN_DOWN
    where ``stopped`` (a (size,) bool mask, tf_core.sim.incidents.stopped), else
    STATUS_FALLBACK where ``fell`` ((n,) bool), else STATUS_LIVE."""
    status = np.full(size, STATUS_OBSTACLE, dtype=np.uint8)
    status[:n] = STATUS_LIVE if fell is None else np.where(fell, STATUS_FALLBACK, STATUS_LIVE)
    if stopped is not None:
        status[:n][stopped[:n]] = STATUS_BROKEN_DOWN
    return status


# RunEvent.event values (as tf_msgs/msg/RunEvent.msg defines them).
EVENT_FINISHED, EVENT_FAILED, EVENT_STOPPED = 1, 2, 3
