"""What tf_world's launch files (launch/ring.launch.py, launch/road.launch.py) share: their
launch description from a table of launch arguments and a function of their values.
``launch`` is imported when called, from a ROS 2 install (it is not on PyPI)."""

from __future__ import annotations

import os
from typing import Callable


def describe(arguments: dict[str, tuple[str, str]], nodes: Callable):
    """The LaunchDescription of a run: one launch argument per entry of ``arguments``
    (name -> (default, description)), the environment every node of a run needs, and
    ``nodes(context)`` (an OpaqueFunction: the nodes and the run's end, from the values)."""
    from launch import LaunchDescription
    from launch.actions import DeclareLaunchArgument, OpaqueFunction, SetEnvironmentVariable
    return LaunchDescription(
        [DeclareLaunchArgument(name, default_value=default, description=text)
         for name, (default, text) in arguments.items()]
        + [SetEnvironmentVariable('ROS_AUTOMATIC_DISCOVERY_RANGE',
                                  os.environ.get('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')),
           SetEnvironmentVariable('PYTHONUNBUFFERED', '1'),
           OpaqueFunction(function=nodes)])
