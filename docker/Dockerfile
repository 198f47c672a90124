# syntax=docker/dockerfile:1
# TrafficFluid on a normal ROS 2 Jazzy install: ROS from apt (the official image), the
# Python packages from requirements/python.txt (the same pinned list as the pip setup),
# the workspace built with colcon by scripts/setup.sh in TF_USE_SYSTEM_ROS=1 mode.
#
#   docker build -f docker/Dockerfile -t trafficfluid:jazzy .     (from the repository root)
#   docker run --rm -it trafficfluid:jazzy                          (scripts/launch_ring.sh)
#
# See docker/README.md (and docker/compose.yaml for one container per node).
FROM ros:jazzy-ros-base-noble

ENV DEBIAN_FRONTEND=noninteractive \
    PYTHONUNBUFFERED=1 \
    PIP_NO_CACHE_DIR=1 \
    PIP_DISABLE_PIP_VERSION_CHECK=1 \
    TF_USE_SYSTEM_ROS=1 \
    RMW_IMPLEMENTATION=rmw_fastrtps_cpp \
    MPLBACKEND=Agg

SHELL ["/bin/bash", "-o", "pipefail", "-c"]

# Build tools for the tf_msgs interface package, venv support, and the ROS packages used
# besides ros-base (most are in ros-base already; named so that the image says what it
# needs). rosbag2 with MCAP storage lets `ros2 bag info/play` read the recorder's bags.
RUN apt-get update \
    && apt-get install -y --no-install-recommends \
        cmake g++ make python3-dev python3-venv python3-pip \
        python3-colcon-common-extensions \
        ros-jazzy-rmw-fastrtps-cpp ros-jazzy-rosgraph-msgs ros-jazzy-std-msgs \
        ros-jazzy-visualization-msgs ros-jazzy-geometry-msgs \
        ros-jazzy-rosbag2 ros-jazzy-rosbag2-storage-mcap \
    && rm -rf /var/lib/apt/lists/*

WORKDIR /opt/trafficfluid

# Python packages first (their own layer: it changes only with requirements/python.txt).
# setup.sh makes .venv (--system-site-packages, so it sees rclpy and colcon) and installs
# requirements/python.txt into it; with no sources yet colcon builds nothing.
COPY requirements/ requirements/
COPY scripts/ scripts/
RUN mkdir -p ros2_ws/src results \
    && bash scripts/setup.sh

# The workspace: setup.sh finds the packages installed (stamp) and runs colcon build.
COPY ros2_ws/src/ ros2_ws/src/
COPY pytest.ini ./
COPY tests/ tests/
# The import check fails the build early if the venv's pinned numpy cannot load the apt
# message packages (PoseWithCovariance has a fixed-size array, converted through numpy).
RUN bash scripts/setup.sh \
    && bash -c 'source scripts/env.sh && python -c "import rclpy, rosbags, tf_core, \
tf_msgs.msg, visualization_msgs.msg; from geometry_msgs.msg import PoseWithCovariance; \
PoseWithCovariance(); tf_msgs.msg.WorldState(); print(\"imports ok\")"'

COPY docker/entrypoint.sh /usr/local/bin/tf-entrypoint
RUN chmod 0755 /usr/local/bin/tf-entrypoint

# Ctrl-C / `docker stop` reach the nodes as SIGINT (the recorder then closes its bag).
STOPSIGNAL SIGINT
ENTRYPOINT ["/usr/local/bin/tf-entrypoint"]
CMD ["bash", "scripts/launch_ring.sh"]
