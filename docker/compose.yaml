# TrafficFluid as separate containers over DDS: world, metrics, two vehicle hosts (75
# vehicles each), the recorder and the RViz/Foxglove markers, one bridge network, one
# ROS_DOMAIN_ID. From the repository root:
#
#   docker compose -f docker/compose.yaml up --build        (Ctrl-C stops, bag closed)
#   TF_SCENARIO=moderate_nudging TF_STEPS=3000 docker compose -f docker/compose.yaml up
#
# The vehicle hosts' first_id/count must cover 0..TF_VEHICLES-1 (here 0-74 and 75-149);
# change them together with TF_VEHICLES. The node parameters are those of
# scripts/launch_ring.sh (world, metrics, vehicle_host). See docker/README.md.
name: trafficfluid

x-ros: &ros
  image: trafficfluid:jazzy
  build:
    context: ..
    dockerfile: docker/Dockerfile
  environment: &ros-env
    ROS_DOMAIN_ID: ${ROS_DOMAIN_ID:-42}
    RMW_IMPLEMENTATION: rmw_fastrtps_cpp
    # Containers are different hosts to DDS: discover over the bridge network (multicast
    # within one subnet works) and talk UDP (no shared memory between containers).
    ROS_AUTOMATIC_DISCOVERY_RANGE: SUBNET
    FASTDDS_BUILTIN_TRANSPORTS: UDPv4
  networks: [tf_net]
  init: true
  stop_signal: SIGINT
  stop_grace_period: 20s

services:
  recorder:
    <<: *ros
    command: >-
      ros2 run tf_metrics recorder --ros-args
      -p bag_path:=/opt/trafficfluid/results/bags/${TF_BAG:-compose_run}
      -p storage:=mcap -p stop_at_end:=true
      -p 'wait_for_publishers:=["/trafficfluid/vehicles/commands=${TF_VEHICLES:-150}","/trafficfluid/metrics=1"]'
    volumes:
      - ../results:/opt/trafficfluid/results

  metrics:
    <<: *ros
    command: >-
      ros2 run tf_metrics metrics --ros-args
      -p result:=/opt/trafficfluid/results/${TF_BAG:-compose_run}_fd.csv
    volumes:
      - ../results:/opt/trafficfluid/results

  vehicles_a:
    <<: *ros
    command: >-
      ros2 run tf_vehicle vehicle_host --ros-args -r __node:=vehicle_host_0
      -p first_id:=0 -p count:=75
      -p scenario:=${TF_SCENARIO:-nominal_nudging} -p family:=${TF_FAMILY:-paper}
      -p v2v_reliability:=${TF_V2V:-best_effort} -p use_sim_time:=true
      -p frame_timeout_s:=240.0

  vehicles_b:
    <<: *ros
    command: >-
      ros2 run tf_vehicle vehicle_host --ros-args -r __node:=vehicle_host_1
      -p first_id:=75 -p count:=75
      -p scenario:=${TF_SCENARIO:-nominal_nudging} -p family:=${TF_FAMILY:-paper}
      -p v2v_reliability:=${TF_V2V:-best_effort} -p use_sim_time:=true
      -p frame_timeout_s:=240.0

  markers:
    <<: *ros
    command: ros2 run tf_metrics markers_node --ros-args -p rate_hz:=10.0
    profiles: [viz]

  world:
    <<: *ros
    # required_state_readers: the world starts once the nodes named metrics and recorder
    # read WorldState (checked by name in the ROS graph), so both get step 0.
    command: >-
      ros2 run tf_world world --ros-args
      -p scenario:=${TF_SCENARIO:-nominal_nudging} -p family:=${TF_FAMILY:-paper}
      -p vehicles:=${TF_VEHICLES:-150} -p seed:=${TF_SEED:-1}
      -p steps:=${TF_STEPS:-6000} -p window:=${TF_WINDOW:-0}
      -p v2v_reliability:=${TF_V2V:-best_effort}
      -p 'required_state_readers:=[metrics,recorder]' -p startup_timeout_s:=120.0
    depends_on: [recorder, metrics, vehicles_a, vehicles_b]

networks:
  tf_net:
    driver: bridge
