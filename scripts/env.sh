# shellcheck shell=bash
# Source me (bash): `source scripts/env.sh`, after `bash scripts/setup.sh`.
# Sets up a shell to run the built TrafficFluid nodes and tests:
#   - default: activates <repo>/.venv (ROS 2 Jazzy from PyPI wheels; the venv is the ROS
#     prefix) and exports AMENT_PREFIX_PATH=<venv> (needed before install/setup.bash);
#   - TF_USE_SYSTEM_ROS=1: sources /opt/ros/jazzy/setup.bash instead, then activates .venv if
#     setup.sh made one (--system-site-packages, requirements/python.txt only); TF_ROS_SETUP
#     names another ROS setup file;
# then sources ros2_ws/install/setup.bash (LD_LIBRARY_PATH and PYTHONPATH for tf_msgs...).
# Works whether or not the caller has `set -u` on; it leaves the caller's options as they were.
# Returns non-zero (does not exit the shell) when something is missing.

_tf_env() {
  local _tf_root _tf_venv _tf_u=0 _tf_ros="${TF_ROS_SETUP:-/opt/ros/jazzy/setup.bash}"
  _tf_root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
  _tf_venv="$_tf_root/.venv"
  case $- in *u*) _tf_u=1 ;; esac
  set +u  # activate and the colcon/ROS setup scripts are not `set -u` safe

  if [ "${TF_USE_SYSTEM_ROS:-0}" = 1 ]; then
    if [ ! -f "$_tf_ros" ]; then
      echo "[env] TF_USE_SYSTEM_ROS=1 but $_tf_ros does not exist" >&2
      [ "$_tf_u" = 1 ] && set -u
      return 1
    fi
    # shellcheck disable=SC1090
    source "$_tf_ros"
    # shellcheck disable=SC1091
    [ -f "$_tf_venv/bin/activate" ] && source "$_tf_venv/bin/activate"
  else
    if [ ! -f "$_tf_venv/bin/activate" ]; then
      echo "[env] $_tf_venv missing: run 'bash scripts/setup.sh' first" \
        "(or TF_USE_SYSTEM_ROS=1 for /opt/ros/jazzy)" >&2
      [ "$_tf_u" = 1 ] && set -u
      return 1
    fi
    # shellcheck disable=SC1091
    source "$_tf_venv/bin/activate"
    case ":${AMENT_PREFIX_PATH:-}:" in
      *":$_tf_venv:"*) ;;
      *) export AMENT_PREFIX_PATH="$_tf_venv${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}" ;;
    esac
  fi

  if [ -f "$_tf_root/ros2_ws/install/setup.bash" ]; then
    # shellcheck disable=SC1091
    source "$_tf_root/ros2_ws/install/setup.bash"
  else
    echo "[env] ros2_ws/install/setup.bash missing: run 'bash scripts/setup.sh'" >&2
    [ "$_tf_u" = 1 ] && set -u
    return 1
  fi
  export TF_ROOT="$_tf_root"
  [ "$_tf_u" = 1 ] && set -u
  return 0
}
if _tf_env; then
  unset -f _tf_env
else
  unset -f _tf_env
  return 1 2>/dev/null || exit 1
fi
