#!/usr/bin/env bash
# The test suite, in tiers (model, nodes, e2e). Expects `source scripts/env.sh` done (the
# Makefile's `make test` does it). Extra arguments go to pytest. pytest's exit code 5
# ("no tests collected") is not a failure here.
set -uo pipefail
cd "$(dirname "$0")/.."
python -m pytest tests "$@"
rc=$?
if [ "$rc" = 5 ]; then
  echo "run_tests: no tests collected"
  exit 0
fi
exit "$rc"
