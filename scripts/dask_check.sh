#!/usr/bin/env bash
# One sweep on every backend of tf_core.studies.scheduler, and with a worker killed: the
# fd.csv files must be byte-identical, the wall_time_s column aside.
#
#   source scripts/env.sh && bash scripts/dask_check.sh [OUT] [sweep options]
#
# OUT (default results/dask_check) gets one folder per run: local/ (2 local processes),
# local_cluster/ (--dask-workers 2), tcp/ (a `dask scheduler` and two separately started
# `dask worker` processes over TCP, as two machines would be) and killed/ (the same, one
# worker killed with SIGKILL once the first runs are in: its run is done again by the
# other). The sweep options default to make quick's sweep. Every run goes fresh
# (--no-resume). Exit status 0 when all four agree and no run is missing or doubled.
set -euo pipefail
cd "$(dirname "$0")/.."
OUT="${1:-results/dask_check}"
shift || true
SWEEP=("$@")
[ ${#SWEEP[@]} -gt 0 ] || SWEEP=(--family authors2019 --quick)
mkdir -p "$OUT"
PIDS=()
cleanup() { for p in "${PIDS[@]}"; do kill "$p" 2>/dev/null || true; done; }
trap cleanup EXIT

sweep() {  # sweep NAME backend options...
  local name=$1; shift
  local t0=$SECONDS
  python -m tf_core.studies.experiment "${SWEEP[@]}" --no-resume --out "$OUT/$name" "$@" \
    > "$OUT/$name.log" 2>&1
  echo "$name: $(($(wc -l < "$OUT/$name/fd.csv") - 1)) runs in $((SECONDS - t0)) s"
}

start_cluster() {  # start_cluster NAME: a scheduler and two workers; sets ADDRESS, WORKERS
  local file="$OUT/$1.scheduler.json"
  rm -f "$file"
  dask scheduler --port 0 --no-dashboard --scheduler-file "$file" \
    > "$OUT/$1.scheduler.log" 2>&1 &
  PIDS+=($!)
  for _ in $(seq 100); do [ -s "$file" ] && break; sleep 0.1; done
  ADDRESS=$(python -c "import json, sys; print(json.load(open(sys.argv[1]))['address'])" "$file")
  WORKERS=()
  for w in 1 2; do
    dask worker "$ADDRESS" --nthreads 1 --no-nanny --no-dashboard \
      > "$OUT/$1.worker$w.log" 2>&1 &
    PIDS+=($!)
    WORKERS+=($!)
  done
}

sweep local --jobs 2
sweep local_cluster --dask-workers 2
start_cluster tcp
sweep tcp --scheduler "$ADDRESS"
start_cluster killed
( while [ "$(grep -c '^\[' "$OUT/killed.log" 2>/dev/null || true)" -lt 2 ]; do sleep 0.2; done
  kill -9 "${WORKERS[0]}"; echo "killed: worker ${WORKERS[0]} killed after 2 runs" ) &
KILLER=$!
sweep killed --scheduler "$ADDRESS"
wait "$KILLER"

# the rows without their wall times; a run (scenario, family, n, seed) twice fails
python - "$OUT" <<'PY'
import csv, sys
out = sys.argv[1]
def rows(name):
    with open(f'{out}/{name}/fd.csv', newline='') as fh:
        got = [{k: v for k, v in r.items() if k != 'wall_time_s'} for r in csv.DictReader(fh)]
    runs = [(r['scenario'], r['family'], r['n'], r['seed']) for r in got]
    return got, len(runs) - len(set(runs))
local, _ = rows('local')
bad = 0
for name in ('local_cluster', 'tcp', 'killed'):
    got, twice = rows(name)
    same = got == local
    print(f'{name}: {len(got)} runs, {"identical to" if same else "DIFFERENT from"} local '
          f'(wall times aside), {twice} twice')
    bad += (not same) + twice
sys.exit(1 if bad else 0)
PY
grep -h -i -E 'remov.*worker|lost|reschedul' "$OUT/killed.scheduler.log" | head -3 || true
