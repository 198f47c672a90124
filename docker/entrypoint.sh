#!/usr/bin/env bash
# Container entry point: the ROS 2 Jazzy install, the venv and the TrafficFluid workspace
# (scripts/env.sh with TF_USE_SYSTEM_ROS=1), then the command (default: launch_ring.sh).
set -e
export TF_USE_SYSTEM_ROS=1
cd /opt/trafficfluid
# shellcheck disable=SC1091
source scripts/env.sh
exec "$@"
