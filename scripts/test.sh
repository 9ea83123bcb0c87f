#!/usr/bin/env bash
# Run the whole soft_quad test suite (pytest, 2 workers). Extra arguments go
# to pytest, e.g. scripts/test.sh -k gait -x
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
[ -f ws/install/setup.bash ] || { echo "[test] run scripts/setup.sh first" >&2; exit 1; }
# shellcheck source=env.sh
source scripts/env.sh
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
export MPLBACKEND=Agg
exec python -m pytest -n "${SOFT_QUAD_TEST_WORKERS:-2}" "$@"
