"""A CAV started by hand on an open road: it asks the world to let it in, learns its
vehicle id when it enters, and ends when it has left the road (docs/ros2_runtime.md, "Open
roads").

    ros2 run tf_vehicle vehicle --ros-args -p scenario:=motorway_onramp \\
        -p family:=authors2019+passing -p entry:=ramp1

:class:`Entering` is the protocol, for the CAV node (:mod:`tf_vehicle.vehicle_node`) that
has an ``entry``:

1. Once the world's service /trafficfluid/world/request_entry is there, it asks once
   (tf_msgs/srv/RequestEntry: the boundary, the vehicle's size and desired speed, its
   sender). The world puts it into that boundary's point queue as one more arrival, or
   refuses, saying why: the CAV logs the reason and exits 1.
2. It waits in the queue: the world lets it in where and when the boundary's rule does
   (the safety filter's invariant holds with it placed, at free-flow speed), and names
   its sender as the driver of that vehicle in the EntryExit of the step; from then on
   the CAV answers each frame for that vehicle id.
3. When EntryExit says that its vehicle left (x = L), the CAV exits 0. A run that ends
   before it entered ends it with 1, saying so.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from tf_msgs.msg import EntryExit
from tf_msgs.srv import RequestEntry

from tf_common import qos, topics
from tf_common.runtime import resolve
from tf_common.status import EXIT_OK

ASK_PERIOD_S = 0.2    # how often it looks for the world's service before asking


class Entering:
    """The entry of one CAV started by hand (see the module docstring).

    Args:
        cav: the CAV node (``vehicle_id`` None until it enters; ``sender``, ``done``,
            ``_fail``).
        entry: the boundary ("upstream", "ramp1", ...).
        length, width: its size, m; desired_speed: m/s.
    """

    def __init__(self, cav: Any, entry: str, length: float, width: float,
                 desired_speed: float) -> None:
        self.cav: Node = cav
        self.entry = entry
        self.request = RequestEntry.Request(entry=entry, length=length, width=width,
                                            desired_speed=desired_speed, sender=cav.sender)
        self.client = cav.create_client(RequestEntry, topics.REQUEST_ENTRY)
        self.sub = cav.create_subscription(EntryExit, topics.ENTRY_EXIT,
                                           self._on_entry_exit, qos.ENTRY_EXIT)
        self.timer = cav.create_timer(ASK_PERIOD_S, self._ask,
                                      clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.queued_at: int | None = None     # the step it joined the queue
        self.entered_at: int | None = None

    def _ask(self) -> None:
        if not self.client.service_is_ready():
            return
        self.timer.cancel()
        self.client.call_async(self.request).add_done_callback(self._answered)

    def _answered(self, future: Any) -> None:
        res = future.result()
        if res is None or not res.accepted:
            why = res.reason if res is not None else 'no answer'
            self.cav._fail(f'the world does not let it in at {self.entry}: {why}')
            return
        self.queued_at = int(res.step)
        self.cav.get_logger().info(f'waits in the {self.entry} queue from step {res.step} '
                                   f'({res.ahead} before it)')

    def _on_entry_exit(self, msg: EntryExit) -> None:
        cav = self.cav
        if cav.vehicle_id is None:
            if self.request.sender in msg.driver:
                i = list(msg.driver).index(self.request.sender)
                cav.vehicle_id = int(msg.entered_id[i])
                cav._cmd.vehicle_id = cav.vehicle_id
                self.entered_at = int(msg.step)
                cav.get_logger().info(
                    f'entered the road at {self.entry} as vehicle {cav.vehicle_id} at step '
                    f'{msg.step} (x {msg.x[i]:.1f} m, y {msg.y[i]:.2f} m, '
                    f'{msg.vx[i]:.1f} m/s)')
        elif cav.vehicle_id in np.asarray(msg.left_id).tolist():
            cav.get_logger().info(f'vehicle {cav.vehicle_id} left the road at step '
                                  f'{msg.step}: done')
            resolve(cav.done, EXIT_OK)

    def on_end(self) -> str | None:
        """Why the run's end is a failure for this CAV (it never entered), or None."""
        if self.entered_at is not None:
            return None
        where = (f'it waited in the {self.entry} queue from step {self.queued_at}'
                 if self.queued_at is not None else 'it never joined a queue')
        return f'the run ended before this vehicle entered ({where})'
