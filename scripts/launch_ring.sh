#!/usr/bin/env bash
# One distributed TrafficFluid run on the ring: the world, the metrics node and N CAV nodes
# over P vehicle_host processes, each its own process group. Waits for the run to end,
# prints the measured flow (last line exactly `flow_veh_h=<value>`), and stops every
# process it started on Ctrl-C/SIGTERM or any failure. Exit status: 0 when the run
# completed and every node exited 0; 1 when a node failed; 2 for a bad option.
#
#   scripts/launch_ring.sh --vehicles 150 --scenario nominal_nudging --steps 600 --seed 1
#   scripts/launch_ring.sh --vehicles 100 --family authors2019+passing --incident 300:0
#   scripts/launch_ring.sh --scenario motorway_onramp --steps 2500 --upstream 0:5000,300:0
#   scripts/launch_ring.sh --help
#
# Nodes are started with `ros2 run <pkg> <exe>` when `ros2` is on PATH, else the installed
# executables ros2_ws/install/<pkg>/lib/<pkg>/<exe>. The script sources scripts/env.sh
# itself when run from a plain shell. Each node writes its output to LOG_DIR/<name>.log
# itself; unless --quiet, a `tail` of that file shows it on the terminal prefixed with
# [name], deaf to the terminal's Ctrl-C (which reaches the whole foreground group), so the
# nodes' last lines are shown after a Ctrl-C too. ROS's own log files go to LOG_DIR/ros.
#
# Adding a node (e.g. a recorder): call `start_node ROLE NAME PKG EXE [ARGS...]` in the
# "nodes" section below. ROLE decides how the run treats it:
#   world      its exit ends the run (exactly one).
#   metrics    must exit 0 by itself after the world (waited for up to END_WAIT_S).
#   vehicle    must not fail; exits on the world's end-of-run event (reliable), else
#              stopped with SIGTERM at the end.
#   companion  must not fail; stopped with SIGTERM after the run (must then exit 0).
#   optional   stopped at the end; its exit status is ignored.
# A metrics or vehicle node that exits 4 ended with the world's failure: the script waits
# for the world and reports its status, whichever exits first.
# A node that reads WorldState and must see step 0 adds its node name to STATE_READERS
# before the world starts (the world waits for those readers, by name).
set -uo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
PROG=launch_ring

core_py() {  # python -c CODE with tf_core importable, before the environment is set up
  local py=python3
  [ -x "$ROOT/.venv/bin/python" ] && py="$ROOT/.venv/bin/python"
  PYTHONPATH="$ROOT/ros2_ws/src/tf_core${PYTHONPATH:+:$PYTHONPATH}" "$py" -c "$1" 2>/dev/null
}

families() {  # the preset families, as tf_core.params.family_names() lists them
  core_py 'from tf_core.params import family_names; print(" | ".join(family_names()))' \
    || echo "see tf_core/presets/scenarios.yaml"
}

hold_risk() {  # tf_core.params.HOLD_RISK, the risk that sets the default hold H
  core_py 'from tf_core.params import HOLD_RISK; print(f"{HOLD_RISK:g}")' \
    || echo "tf_core.params.HOLD_RISK's"
}

roads() {  # the open-road presets, as tf_core.params.road_names() lists them
  core_py 'from tf_core.params import road_names; print(" ".join(road_names()))'
}

usage() {
  cat <<EOF
usage: scripts/launch_ring.sh [options]

One distributed run of the TrafficFluid ring (world + metrics + N CAV nodes in P vehicle
host processes). Prints the FD point; the last line is exactly flow_veh_h=<value>.
An open road (docs/roads.md), --scenario one of
  $(roads | sed 's/ /, /g'):
the world and P vehicle hosts whose pools of CAV nodes take the vehicles as they enter;
the last line is what python -m tf_core.run prints for the same options.

  --vehicles N          number of vehicles n [150]
  --scenario NAME       preset scenario [nominal_nudging]
  --family F            preset family: $(families) [paper]
  --steps K             steps of the run; 0 = the scenario's (6000) [0]
  --window W            flow window in steps; 0 = the scenario's, capped at K [0]
  --seed S              seed of the initial state [1]
  --safety NAME         none (the strategy alone), layer (our first safety layer) or
                        filter (the 2-D safety filter, docs/safety.md) [filter]
  --raw-strategy        the same as --safety none
  --processes P         vehicle_host processes, vehicles split in contiguous blocks [2]
  --domain-id D         ROS_DOMAIN_ID of the run, 0..232 [\$ROS_DOMAIN_ID or 0]
  --result FILE         CSV file for the run's FD point [LOG_DIR/result.csv]
  --log-dir DIR         node logs [a new /tmp/tf_ring.XXXXXX]
  --dump-npz FILE       the world writes the trajectories (x,y,vx,vy,fx,fy) to FILE
  --record DIR          record every topic of the run to the rosbag2 bag DIR (the
                        project's recorder node; must not exist yet)
  --state-reader NAME   the world also waits for this WorldState reader, by node name,
                        before step 0 (repeatable; e.g. a recorder started by hand)
  --storage S           bag storage: mcap | sqlite3 [mcap]
  --no-markers          do not publish /trafficfluid/markers (RViz2/Foxglove)
  --markers-rate HZ     MarkerArray rate, Hz [5]
  --v2v-reliability R   best_effort | reliable, QoS of beacons and commands [best_effort]
  V2V radio (defaults: a perfect radio, every beacon within Delta at once; the options of
  python -m tf_core.run, given to the world and every vehicle):
  --v2v-range M         beacons reach receivers within this ring distance, m [Delta]
  --v2v-loss P          chance that a beacon is lost on a link, in [0, 1) [0]
  --v2v-latency K       beacons are delivered K steps after sending [0]
  --v2v-loss-model M    bernoulli (independent losses) | gilbert_elliott (bursts)
                        [bernoulli]
  --v2v-burst B         mean loss burst of gilbert_elliott, steps [4]
  --v2v-hold H          assumption H of docs/safety.md: a sender in range for H sending
                        steps is heard at least once [1 without loss, else from a
                        $(hold_risk) risk]
  Mixed traffic (docs/mixed_traffic.md; default: every vehicle a CAV car; the options of
  python -m tf_core.run, given to the world and every vehicle):
  --cav-share S         the CAVs' share, the rest human drivers, whom the world drives
                        (the hosts drive the CAVs only) [1]
  --truck-share S       the trucks' share, 12-17 m, lower braking and acceleration [0]
  --emergency N         this many of the CAV cars are emergency vehicles [0]
  Incidents (default: none; the options of python -m tf_core.run, given to the world):
  --incident STEP:ID[,ID...]
                        vehicles ID... break down at step STEP: the world gives them the
                        backup command (brake to a stop, stay) whatever they send
                        (repeatable)
  --lane-drop           the authors' lane-drop block: a stationary 0.25 L x 3.0 m obstacle
                        against the right edge, from x = 0 to 0.25 L (a vehicle of the
                        frame that has no node)
  --executor E          events | single, executor of every node [events]
  --no-shared-evaluation  each CAV computes itself even inside a host
  --profile             world and hosts log where the time goes (profile {json} lines)
  Open roads (the options of python -m tf_core.run):
  --upstream Q|T:Q,...  the upstream demand, veh/h [the preset's]
  --ramp Q|T:Q,...      an on-ramp's demand, veh/h, one per on-ramp in order [the preset's]
  --road-length M       the road's length, m (python -m tf_core.run's --length) [the
                        preset's]
  --pool N              CAV nodes each host makes at the start [the demand's peak over the
                        road at 25 m/s, split over the hosts]; a pool grows when all taken
  --extra-vehicle ID    also start one single-CAV 'vehicle' process for ID (repeatable;
                        e.g. to check duplicate or unknown vehicle ids)
  --world-param P:=V    extra world parameter, e.g. step_timeout_s:=1.0 (repeatable)
  --startup-timeout S   seconds for discovery and the step-0 handshake [60]
  --quiet               node output to the log files only
  -h, --help            this help

Environment: ROS_AUTOMATIC_DISCOVERY_RANGE defaults to LOCALHOST.
EOF
}

die_usage() { echo "$PROG: $*" >&2; echo "(see scripts/launch_ring.sh --help)" >&2; exit 2; }
log() { printf '[%s] %s\n' "$PROG" "$*" >&2; }

is_uint() { [[ "$1" =~ ^[0-9]+$ ]]; }
need_uint() {  # name value accepted-range-text [min] [max]
  local name=$1 v=$2 accepted=$3 min=${4:-0} max=${5:-}
  if ! is_uint "$v" || [ "$v" -lt "$min" ] || { [ -n "$max" ] && [ "$v" -gt "$max" ]; }; then
    die_usage "$name=$v is invalid: accepted range is $accepted"
  fi
}

# --- options ---------------------------------------------------------------------------
VEHICLES=150 SCENARIO=nominal_nudging FAMILY=paper STEPS=0 WINDOW=0 SEED=1 PROCESSES=2
DOMAIN_ID="${ROS_DOMAIN_ID:-0}" RESULT="" LOG_DIR="" DUMP_NPZ="" SAFETY=filter QUIET=0
RECORD="" STORAGE=mcap MARKERS=1 MARKERS_RATE=5
V2V=best_effort EXECUTOR=events SHARED=true STARTUP_TIMEOUT=60 PROFILE=false
EXTRA_VEHICLES=() WORLD_PARAMS=() STATE_READERS=(metrics) RADIO=() INCIDENTS=() LANE_DROP=false
UPSTREAM="" RAMPS=() POOL="" ROAD_LENGTH="" GIVEN=() CAV_SHARE=1 TRUCK_SHARE=0 EMERGENCY=0
while [ $# -gt 0 ]; do
  opt=$1
  case "$opt" in
    -h|--help) usage; exit 0 ;;
    --raw-strategy) SAFETY=none; shift; continue ;;
    --quiet) QUIET=1; shift; continue ;;
    --no-shared-evaluation) SHARED=false; shift; continue ;;
    --profile) PROFILE=true; shift; continue ;;
    --no-markers) MARKERS=0; shift; continue ;;
    --lane-drop) LANE_DROP=true; shift; continue ;;
  esac
  case "${opt%%=*}" in
    --vehicles|--scenario|--family|--steps|--window|--seed|--processes|--domain-id|\
    --result|--log-dir|--dump-npz|--safety|--v2v-reliability|--executor|--extra-vehicle|\
    --world-param|--startup-timeout|--record|--storage|--markers-rate|--state-reader|\
    --v2v-range|--v2v-loss|--v2v-latency|--v2v-loss-model|--v2v-burst|--v2v-hold|\
    --incident|--upstream|--ramp|--pool|--road-length|--cav-share|--truck-share|\
    --emergency) ;;
    *) die_usage "unknown option '${opt%%=*}'" ;;
  esac
  val=""
  case "$opt" in
    --*=*) val=${opt#*=}; opt=${opt%%=*} ;;
    --*) [ $# -ge 2 ] || die_usage "$opt needs a value"; val=$2; shift ;;
    *) die_usage "unknown argument '$opt'" ;;
  esac
  shift
  GIVEN+=("$opt")
  case "$opt" in
    --vehicles) VEHICLES=$val ;;
    --scenario) SCENARIO=$val ;;
    --family) FAMILY=$val ;;
    --steps) STEPS=$val ;;
    --window) WINDOW=$val ;;
    --seed) SEED=$val ;;
    --processes) PROCESSES=$val ;;
    --domain-id) DOMAIN_ID=$val ;;
    --result) RESULT=$val ;;
    --log-dir) LOG_DIR=$val ;;
    --dump-npz) DUMP_NPZ=$val ;;
    --safety) SAFETY=$val ;;
    --v2v-reliability) V2V=$val ;;
    --executor) EXECUTOR=$val ;;
    --extra-vehicle) EXTRA_VEHICLES+=("$val") ;;
    --world-param) WORLD_PARAMS+=("$val") ;;
    --startup-timeout) STARTUP_TIMEOUT=$val ;;
    --record) RECORD=$val ;;
    --storage) STORAGE=$val ;;
    --markers-rate) MARKERS_RATE=$val ;;
    --state-reader) STATE_READERS+=("$val") ;;
    --upstream) UPSTREAM=$val ;;
    --ramp) RAMPS+=("\"$val\"") ;;
    --pool) POOL=$val ;;
    --road-length) ROAD_LENGTH=$val ;;
    # mixed traffic: node parameters of the world and every vehicle, checked by the nodes
    --cav-share) CAV_SHARE=$val ;;
    --truck-share) TRUCK_SHARE=$val ;;
    --emergency) EMERGENCY=$val ;;
    # the radio: node parameters v2v_*, checked by the nodes (one-line error, exit 2)
    --v2v-range|--v2v-loss|--v2v-latency|--v2v-loss-model|--v2v-burst|--v2v-hold)
      [ -n "$val" ] || die_usage "$opt needs a value"
      p=${opt#--}
      RADIO+=(-p "${p//-/_}:=$val") ;;
    # incidents: the world parameter incidents, a string array checked by the world
    --incident)
      [ -n "$val" ] || die_usage "$opt needs a value"
      val=${val//\\/\\\\}
      INCIDENTS+=("\"${val//\"/\\\"}\"") ;;
    *) die_usage "unknown option '$opt'" ;;
  esac
done
OPEN=0
case " $(roads) " in *" $SCENARIO "*) OPEN=1 ;; esac
if [ "$OPEN" = 1 ]; then
  for opt in "${GIVEN[@]}"; do
    case "$opt" in --vehicles|--incident|--extra-vehicle|--window|--state-reader)
      die_usage "$opt is invalid on an open road (--scenario=$SCENARIO): accepted only on a" \
        "ring; an open road's vehicles come from its demand (--upstream, --ramp)" ;;
    --cav-share|--truck-share|--emergency)
      die_usage "$opt is invalid on an open road (--scenario=$SCENARIO): accepted only on a" \
        "ring (mixed traffic runs on the ring only, docs/mixed_traffic.md)" ;;
    esac
  done
  # the road's own family unless --family is given (python -m tf_core.run's default)
  [[ " ${GIVEN[*]} " == *" --family "* ]] \
    || FAMILY=$(core_py "from tf_core.params import road_family as f; print(f('$SCENARIO'))")
  [ -z "$POOL" ] || need_uint --pool "$POOL" "an integer >= 1" 1
  [ "$LANE_DROP" = false ] || die_usage "--lane-drop is invalid on an open road: accepted" \
    "only on a ring (motorway_lanedrop is the open road's lane drop)"
  STATE_READERS=()
  VEHICLES=$PROCESSES     # the hosts' count check below
elif [ -n "$UPSTREAM" ] || [ ${#RAMPS[@]} -gt 0 ] || [ -n "$POOL" ] || [ -n "$ROAD_LENGTH" ]
then
  die_usage "--upstream, --ramp, --pool and --road-length are invalid on a ring: accepted" \
    "only on an open road (--scenario one of: $(roads))"
fi
need_uint --vehicles "$VEHICLES" "an integer >= 1" 1
need_uint --steps "$STEPS" "an integer >= 0 (0 = the scenario's)"
need_uint --window "$WINDOW" "an integer >= 0 (0 = the scenario's)"
need_uint --seed "$SEED" "an integer >= 0"
need_uint --processes "$PROCESSES" "an integer in [1, --vehicles=$VEHICLES]" 1 "$VEHICLES"
need_uint --domain-id "$DOMAIN_ID" "an integer in [0, 232]" 0 232
need_uint --startup-timeout "$STARTUP_TIMEOUT" "an integer >= 1 (seconds)" 1
for v in "${EXTRA_VEHICLES[@]}"; do
  need_uint --extra-vehicle "$v" "an integer in [0, 4294967295]" 0 4294967295
done
case "$SAFETY" in none|layer|filter) ;; *)
  die_usage "--safety=$SAFETY is invalid: accepted are none, layer, filter" ;; esac
case "$V2V" in best_effort|reliable) ;; *)
  die_usage "--v2v-reliability=$V2V is invalid: accepted are best_effort, reliable" ;; esac
case "$EXECUTOR" in events|single) ;; *)
  die_usage "--executor=$EXECUTOR is invalid: accepted are events, single" ;; esac
case "$STORAGE" in mcap|sqlite3) ;; *)
  die_usage "--storage=$STORAGE is invalid: accepted are mcap, sqlite3" ;; esac
[[ "$MARKERS_RATE" =~ ^[0-9]+([.][0-9]+)?$ ]] && [ "$MARKERS_RATE" != 0 ] \
  || die_usage "--markers-rate=$MARKERS_RATE is invalid: accepted range is a number > 0"
if [ -n "$RECORD" ] && [ -e "$RECORD" ]; then
  die_usage "--record=$RECORD is invalid: accepted is a path that does not exist yet"
fi
for wp in "${WORLD_PARAMS[@]}"; do
  [[ "$wp" == *:=* ]] || die_usage "--world-param=$wp is invalid: accepted form is NAME:=VALUE"
done

# --- environment -----------------------------------------------------------------------
if [ -z "${TF_ROOT:-}" ] || ! python -c 'import rclpy, tf_msgs' 2>/dev/null; then
  # shellcheck disable=SC1091
  source "$ROOT/scripts/env.sh" || { log "ERROR: could not source scripts/env.sh"; exit 1; }
fi
export ROS_DOMAIN_ID="$DOMAIN_ID"
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
export PYTHONUNBUFFERED=1
if [ -z "$LOG_DIR" ]; then
  LOG_DIR=$(mktemp -d /tmp/tf_ring.XXXXXX)
else
  mkdir -p "$LOG_DIR" || { log "ERROR: cannot create --log-dir $LOG_DIR"; exit 1; }
fi
export ROS_LOG_DIR="$LOG_DIR/ros"
RESULT=${RESULT:-$LOG_DIR/result.csv}
rm -f "$RESULT"

if command -v ros2 >/dev/null 2>&1; then
  node_cmd() { echo ros2 run "$1" "$2"; }
else
  node_cmd() {
    local exe="$ROOT/ros2_ws/install/$1/lib/$1/$2"
    [ -x "$exe" ] || { log "ERROR: $exe not found: run scripts/setup.sh"; return 1; }
    echo "$exe"
  }
fi

# --- an open road's demand, checked, and the pools' size ------------------------------
if [ "$OPEN" = 1 ]; then
  SIZE=$(python - "$SCENARIO" "$FAMILY" "$PROCESSES" "$ROAD_LENGTH" "$UPSTREAM" \
    "${RAMPS[@]}" <<'EOF'
import sys
from tf_common.pools import pool_size
from tf_core.params import ParameterError, load_scenario
from tf_core.sim.options import demand_of
name, family, hosts, length, upstream = sys.argv[1:6]
ramps = [r.strip('"') for r in sys.argv[6:]]
try:
    metres = float(length or 0)
except ValueError:
    sys.exit(f'launch_ring: --road-length={length} is invalid: accepted range is a number, m')
try:
    s = load_scenario(name, family)
    if metres:
        s = s.replace(road={'length': metres})
    s = s.replace(demand=demand_of(upstream, ramps))
except ParameterError as err:
    sys.exit(f'launch_ring: {err}')
print(pool_size(s, int(hosts)))
EOF
) || { echo "(see scripts/launch_ring.sh --help)" >&2; exit 2; }
  POOL=${POOL:-$SIZE}
fi

# --- process bookkeeping ---------------------------------------------------------------
NODE_PIDS=() NODE_NAMES=() NODE_ROLES=() SHOW_PIDS=()
declare -A NODE_RC=() LOST_VEHICLES=()
END_WAIT_S=120       # metrics and recorder: time to exit after the world (a loaded
                     # recorder drains its backlog first)
VEHICLE_GRACE_S=5    # vehicles: time to exit on the final frame
STOP_GRACE_S=10      # SIGTERM -> SIGKILL
SHOW_GRACE_S=5       # the terminal copies of the nodes' output: time to show the rest

start_node() {  # ROLE NAME PKG EXE [ARGS...]: start in its own process group; remember it
  local role=$1 name=$2 pkg=$3 exe=$4 cmd
  shift 4
  cmd=$(node_cmd "$pkg" "$exe") || return 1
  local logf="$LOG_DIR/$name.log" pid
  : >"$logf"
  # setsid: the node leads a process group of its own (its pid is the group id), so a
  # Ctrl-C in the terminal reaches it only through this script's SIGTERM.
  # shellcheck disable=SC2086  # cmd is 'ros2 run pkg exe' or one path
  setsid $cmd "$@" >"$logf" 2>&1 </dev/null &
  pid=$!
  NODE_PIDS+=("$pid") NODE_NAMES+=("$name") NODE_ROLES+=("$role")
  if [ "$QUIET" != 1 ]; then
    # the terminal's copy: ignores SIGINT (inherited by tail and sed), ends after the node
    (trap '' INT; tail -n +1 -F --pid="$pid" "$logf" 2>/dev/null | sed -u "s/^/[$name] /") &
    SHOW_PIDS+=($!)
  fi
}

show_rest() {  # let the terminal copies show the nodes' last lines (they end after them)
  local pid t_end=$((SECONDS + SHOW_GRACE_S))
  for pid in "${SHOW_PIDS[@]}"; do
    while kill -0 "$pid" 2>/dev/null && [ $SECONDS -lt $t_end ]; do sleep 0.1; done
    kill -TERM "$pid" 2>/dev/null
  done
  SHOW_PIDS=()
}

# The helpers below run no subshell or external command: bash drops a SIGINT that arrives
# while it waits for a foreground child that does not itself die of it (here: a signal sent
# to this script alone, e.g. kill -INT), so the waiting loop must never have one.
alive_pids() {  # ALIVE := pids of started nodes whose exit has not been collected
  local i
  ALIVE=""
  for i in "${!NODE_PIDS[@]}"; do
    [ -z "${NODE_RC[$i]+x}" ] && ALIVE+="${NODE_PIDS[$i]} "
  done
}

running() {  # pid is alive and not a zombie
  local stat st
  { read -r stat < "/proc/$1/stat"; } 2>/dev/null || return 1
  st=${stat##*) }
  st=${st%% *}
  [ -n "$st" ] && [ "$st" != Z ]
}

index_of() {  # IDX := the index of node pid $1
  local i
  IDX=""
  for i in "${!NODE_PIDS[@]}"; do
    [ "${NODE_PIDS[$i]}" = "$1" ] && { IDX=$i; return; }
  done
}

reap_exited() {  # collect one node that has exited already, if any; sets REAPED
  local pid rc
  for pid in $ALIVE; do
    if ! running "$pid"; then
      wait "$pid"; rc=$?
      index_of "$pid"; REAPED=$IDX; NODE_RC[$REAPED]=$rc
      return 0
    fi
  done
  return 1
}

reap() {  # wait for one node (up to $1 s, 0 = no limit); sets REAPED to its index or ''
  local limit=$1 pid rc
  REAPED=""
  alive_pids
  [ -n "$ALIVE" ] || return 1
  if [ "$limit" -gt 0 ]; then
    local t_end=$((SECONDS + limit))
    while [ $SECONDS -lt $t_end ]; do
      reap_exited && return 0
      sleep 0.1
    done
    return 1
  fi
  # a node that exited while this script did something else is collected first: wait -n
  # then waits only for the ones still running
  reap_exited && return 0
  # shellcheck disable=SC2086
  wait -n -p pid $ALIVE; rc=$?
  [ -n "${pid:-}" ] || return 1
  index_of "$pid"; REAPED=$IDX; NODE_RC[$REAPED]=$rc
  return 0
}

stop_nodes() {  # SIGTERM to every live node's process group, SIGKILL after STOP_GRACE_S
  # (SIGTERM, not SIGINT: background jobs of a script start with SIGINT ignored, so a node
  # still importing would miss it; rclpy shuts down cleanly on either once initialised.)
  local pid t_end
  alive_pids
  [ -n "$ALIVE" ] || return 0
  for pid in $ALIVE; do kill -TERM -- "-$pid" 2>/dev/null; done
  t_end=$((SECONDS + STOP_GRACE_S))
  alive_pids
  while [ -n "$ALIVE" ] && [ $SECONDS -lt $t_end ]; do
    reap 1 || true
    alive_pids
  done
  for pid in $ALIVE; do
    index_of "$pid"
    log "node ${NODE_NAMES[$IDX]} did not stop: SIGKILL"
    kill -KILL -- "-$pid" 2>/dev/null
    wait "$pid" 2>/dev/null
    NODE_RC[$IDX]=137
  done
}

STOPPING=0
on_signal() {
  trap '' INT TERM
  STOPPING=1
  log "$1: stopping all nodes"
  stop_nodes
  show_rest
  if [ "$1" = INT ]; then exit 130; fi
  exit 143
}
on_exit() {
  local rc=$?
  trap - EXIT
  alive_pids
  [ -n "$ALIVE" ] && stop_nodes
  show_rest
  exit "$rc"
}
trap 'on_signal INT' INT
trap 'on_signal TERM' TERM
trap on_exit EXIT

fail() {  # a node failed: report, stop everything, exit 1
  log "ERROR: $*"
  log "stopping all nodes (logs in $LOG_DIR)"
  stop_nodes
  show_rest
  exit 1
}

# --- nodes -----------------------------------------------------------------------------
# vehicles give up without frames only after the world's own startup timeout
FRAME_TIMEOUT=$((STARTUP_TIMEOUT + 60))
COMMON=(-p "scenario:=$SCENARIO" -p "family:=$FAMILY" -p "safety:=$SAFETY"
        -p "v2v_reliability:=$V2V" -p "executor:=$EXECUTOR" "${RADIO[@]}")
[ -n "$ROAD_LENGTH" ] && COMMON+=(-p "road_length:=$ROAD_LENGTH")
MIXED=0
if [ "$CAV_SHARE" != 1 ] || [ "$TRUCK_SHARE" != 0 ] || [ "$EMERGENCY" != 0 ]; then
  MIXED=1
  COMMON+=(-p "cav_share:=$CAV_SHARE" -p "truck_share:=$TRUCK_SHARE"
           -p "emergency:=$EMERGENCY")
fi
if [ "$MIXED" = 1 ] && [ "$OPEN" = 0 ]; then
  # the CAVs' ids (the world drives the humans), split over the hosts
  CAV_IDS=$(python - "$SCENARIO" "$FAMILY" "$SAFETY" "$VEHICLES" "$SEED" "$CAV_SHARE" \
    "$TRUCK_SHARE" "$EMERGENCY" <<'EOF'
import sys
from tf_core.params import ParameterError, load_scenario
from tf_core.sim import kinds
name, family, safety, n, seed, cav, truck, emergency = sys.argv[1:]
try:
    s = load_scenario(name, family, strategy={'safety': safety},
                      traffic={'cav_share': float(cav), 'truck_share': float(truck),
                               'emergency': int(emergency)})
    cavs = kinds.cav_ids(s, int(n), int(seed))
except (ParameterError, ValueError) as err:
    sys.exit(f'launch_ring: --cav-share/--truck-share/--emergency: {err}')
print(' '.join(map(str, cavs)))
EOF
  ) || exit 2
  read -r -a CAV_LIST <<< "$CAV_IDS"
  if [ "${#CAV_LIST[@]}" -lt "$PROCESSES" ]; then
    log "only ${#CAV_LIST[@]} CAV(s) among the $VEHICLES vehicles: that many vehicle hosts"
    PROCESSES=${#CAV_LIST[@]}
  fi
  log "mixed traffic: ${#CAV_LIST[@]} CAVs, $((VEHICLES - ${#CAV_LIST[@]})) human drivers" \
      "(driven by the world), truck share $TRUCK_SHARE, $EMERGENCY emergency vehicle(s)"
fi
WHAT="n=$VEHICLES"
[ "$OPEN" = 1 ] && WHAT="open road"
log "$WHAT $SCENARIO ($FAMILY, safety=$SAFETY) K=$STEPS seed=$SEED over" \
    "$PROCESSES vehicle process(es), ROS_DOMAIN_ID=$ROS_DOMAIN_ID, logs in $LOG_DIR"
[ ${#RADIO[@]} -gt 0 ] && log "V2V radio: ${RADIO[*]}"
[ ${#INCIDENTS[@]} -gt 0 ] && log "incidents: ${INCIDENTS[*]}"
[ "$LANE_DROP" = true ] && log "the lane-drop block"

if [ -n "$RECORD" ]; then
  # a required WorldState reader (by name): the bag then holds every step from 0
  mkdir -p "$(dirname "$RECORD")" || fail "cannot create the folder of --record $RECORD"
  # it subscribes to WorldState (and so lets the world start) only once it has matched
  # every command writer and the metrics (and markers) writer: no command is missing; it
  # ends by itself after the world's end-of-run event, with everything sent before it
  if [ "$OPEN" = 1 ]; then   # the pools' CAV nodes (no metrics node on an open road)
    WAIT_FOR="\"/trafficfluid/vehicles/commands=$((POOL * PROCESSES))\""
  else
    WRITERS=$VEHICLES
    [ "$MIXED" = 1 ] && WRITERS=${#CAV_LIST[@]}
    WAIT_FOR="\"/trafficfluid/vehicles/commands=$WRITERS\",\"/trafficfluid/metrics=1\""
  fi
  [ "$MARKERS" = 1 ] && WAIT_FOR="$WAIT_FOR,\"/trafficfluid/markers=1\""
  start_node metrics recorder tf_metrics recorder --ros-args -p "bag_path:=$RECORD" \
    -p "storage:=$STORAGE" -p "wait_for_publishers:=[$WAIT_FOR]" \
    -p "wait_timeout_s:=$STARTUP_TIMEOUT" -p stop_at_end:=true \
    -p "executor:=$EXECUTOR" || fail "cannot start recorder"
  STATE_READERS+=(recorder)
fi
if [ "$MARKERS" = 1 ]; then
  # not waited for: it shows the newest step only
  start_node optional markers tf_metrics markers_node --ros-args \
    -p "rate_hz:=$MARKERS_RATE" -p style:=cube_lists || fail "cannot start markers"
fi
[ "$OPEN" = 1 ] || start_node metrics metrics tf_metrics metrics --ros-args \
  -p "result:=$RESULT" -p "executor:=$EXECUTOR" || fail "cannot start metrics"

READERS=$(IFS=,; echo "${STATE_READERS[*]}")
WORLD_ARGS=(-p "seed:=$SEED" -p "steps:=$STEPS"
            -p "window:=$WINDOW" -p "required_state_readers:=[${READERS:-\"\"}]"
            -p "startup_timeout_s:=$STARTUP_TIMEOUT" -p "profile:=$PROFILE"
            -p "lane_drop:=$LANE_DROP")
if [ "$OPEN" = 1 ]; then
  HOSTS=$(for ((h = 0; h < PROCESSES; h++)); do printf 'vehicle_host_%d,' "$h"; done)
  WORLD_ARGS+=(-p "required_hosts:=[${HOSTS%,}]")
  [ -n "$UPSTREAM" ] && WORLD_ARGS+=(-p "upstream:=$UPSTREAM")
  [ ${#RAMPS[@]} -gt 0 ] && WORLD_ARGS+=(-p "ramps:=[$(IFS=,; echo "${RAMPS[*]}")]")
  log "open road: $PROCESSES host(s), a pool of $POOL CAV nodes each"
else
  WORLD_ARGS+=(-p "vehicles:=$VEHICLES")
fi
[ ${#INCIDENTS[@]} -gt 0 ] && WORLD_ARGS+=(-p "incidents:=[$(IFS=,; echo "${INCIDENTS[*]}")]")
[ -n "$DUMP_NPZ" ] && WORLD_ARGS+=(-p "dump_npz:=$DUMP_NPZ")
for wp in "${WORLD_PARAMS[@]}"; do WORLD_ARGS+=(-p "$wp"); done
start_node world world tf_world world --ros-args "${COMMON[@]}" "${WORLD_ARGS[@]}" \
  || fail "cannot start world"

first=0
for ((h = 0; h < PROCESSES; h++)); do
  count=$(( (VEHICLES * (h + 1)) / PROCESSES - first ))
  if [ "$OPEN" = 1 ]; then   # pool h: the vehicles the world gives vehicle_host_h
    WHICH=(-p "pool:=$POOL" -p "pool_index:=$h")
  elif [ "$MIXED" = 1 ]; then   # block h of the CAVs' ids
    lo=$(( (${#CAV_LIST[@]} * h) / PROCESSES )) hi=$(( (${#CAV_LIST[@]} * (h + 1)) / PROCESSES ))
    WHICH=(-p "vehicle_ids:=[$(IFS=,; echo "${CAV_LIST[*]:lo:hi-lo}")]"
           -p "vehicles:=$VEHICLES" -p "seed:=$SEED")
  else
    WHICH=(-p "first_id:=$first" -p "count:=$count")
  fi
  start_node vehicle "vehicles_$h" tf_vehicle vehicle_host --ros-args \
    -r "__node:=vehicle_host_$h" "${WHICH[@]}" \
    -p "shared_evaluation:=$SHARED" -p "profile:=$PROFILE" -p use_sim_time:=true \
    -p "frame_timeout_s:=$FRAME_TIMEOUT" "${COMMON[@]}" \
    || fail "cannot start vehicle host $h"
  first=$((first + count))
done
for v in "${EXTRA_VEHICLES[@]}"; do
  start_node vehicle "vehicle_$v" tf_vehicle vehicle --ros-args -p "vehicle_id:=$v" \
    -p use_sim_time:=true -p "frame_timeout_s:=$FRAME_TIMEOUT" "${COMMON[@]}" \
    || fail "cannot start vehicle $v"
done

EXIT_RUN_FAILED=4  # a node ended on the world's RunEvent FAILED (tf_common/status.py)
world_exit_first() {  # SECONDS: a node failed; if the world failed the run, it is the cause
  local i t_end=$((SECONDS + $1))
  for i in "${!NODE_PIDS[@]}"; do
    [ "${NODE_ROLES[$i]}" = world ] || continue
    while running "${NODE_PIDS[$i]}" && [ $SECONDS -lt $t_end ]; do sleep 0.1; done
    running "${NODE_PIDS[$i]}" && return 0
    wait "${NODE_PIDS[$i]}"; NODE_RC[$i]=$?
    [ "${NODE_RC[$i]}" = 0 ] \
      || fail "world exited with status ${NODE_RC[$i]} (see $LOG_DIR/world.log)"
  done
}
follow_world() {  # RC: a node's status. It followed the world's failure: wait for the
  # world, report it; it failed by itself: the world may have failed too, 5 s to show it
  if [ "$1" = "$EXIT_RUN_FAILED" ]; then
    world_exit_first "$END_WAIT_S"
  else
    world_exit_first 5
  fi
}

# --- wait for the run ------------------------------------------------------------------
WORLD_RC=""
while [ -z "$WORLD_RC" ]; do
  reap 0 || fail "lost track of the nodes"
  i=$REAPED name=${NODE_NAMES[$i]} role=${NODE_ROLES[$i]} rc=${NODE_RC[$i]}
  case "$role" in
    world) WORLD_RC=$rc
           [ "$rc" = 0 ] || fail "world exited with status $rc (see $LOG_DIR/world.log)" ;;
    optional) log "note: $name exited ($rc)" ;;
    metrics) if [ "$rc" != 0 ]; then
               follow_world "$rc"
               fail "$name exited with status $rc before the world ended"
             fi ;;
    vehicle) if [ "$rc" -ge 128 ]; then  # killed: the world's policy covers its vehicles
               LOST_VEHICLES[$i]=1
               log "WARNING: $name was killed (status $rc): the world falls back, then" \
                   "drops its vehicles (lock-step policy); the run goes on"
             elif [ "$rc" != 0 ]; then
               follow_world "$rc"
               fail "$name exited with status $rc"
             fi ;;
    *) [ "$rc" = 0 ] || fail "$name exited with status $rc"
       log "note: $name exited before the world ended" ;;
  esac
done

# The world ended the run: metrics and recorder finish by themselves, vehicles on the
# world's end-of-run event.
wait_role() {  # ROLE SECONDS: wait for every live node of ROLE to exit
  local role=$1 t_end=$((SECONDS + $2)) i left
  while [ $SECONDS -lt $t_end ]; do
    left=0
    for i in "${!NODE_PIDS[@]}"; do
      [ -z "${NODE_RC[$i]+x}" ] && [ "${NODE_ROLES[$i]}" = "$role" ] && left=1
    done
    [ "$left" = 0 ] && return 0
    reap 1 || true
  done
  return 1
}
wait_role metrics "$END_WAIT_S" || fail "metrics or recorder did not finish within ${END_WAIT_S} s"
wait_role vehicle "$VEHICLE_GRACE_S" || true
stop_nodes
show_rest
for i in "${!NODE_PIDS[@]}"; do
  rc=${NODE_RC[$i]:-?} role=${NODE_ROLES[$i]}
  if [ "$rc" != 0 ] && [ "$role" != optional ] && [ -z "${LOST_VEHICLES[$i]+x}" ]; then
    fail "${NODE_NAMES[$i]} exited with status $rc"
  fi
done

if [ "$OPEN" = 1 ]; then   # the world's last lines: the batch run's result
  LAST=$(grep -o 'flow_veh_h=.*' "$LOG_DIR/world.log" | tail -n 1)
  [ -n "$LAST" ] || fail "no result in $LOG_DIR/world.log"
  grep -o "\[world\]: $SCENARIO seed=.*" "$LOG_DIR/world.log" | tail -n 1 \
    | sed "s/^\[world\]: /[$PROG] /" >&2
  echo "$LAST"
  exit 0
fi
[ -s "$RESULT" ] || fail "no result in $RESULT"
python - "$RESULT" <<'EOF' || fail "cannot read $RESULT"
import csv, sys
row = next(csv.DictReader(open(sys.argv[1])))
print(f"[launch_ring] {row['scenario']} n={row['n']} seed={row['seed']} K={row['steps']}: "
      f"density {float(row['density_veh_km']):.1f} veh/km, speed "
      f"{float(row['mean_speed_m_s']):.2f} m/s, crossings {row['detector_crossings']}, "
      f"crashes {row['crashes']}, road exits {row['road_exits']}, "
      f"{row['steps_per_s']} steps/s (result: {sys.argv[1]})", file=sys.stderr)
print(f"flow_veh_h={row['flow_veh_h']}")
EOF
exit 0
