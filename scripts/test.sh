#!/usr/bin/env bash
# Run the whole soft_quad test suite (pytest, 2 workers). Extra arguments go
# to pytest, e.g. scripts/test.sh -k gait -x
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
# Set-up first: a no-op (well under a second) when nothing changed, the whole
# set-up on a fresh clone.
bash scripts/setup.sh >/tmp/soft_quad-setup.$$.log 2>&1 || { cat /tmp/soft_quad-setup.$$.log >&2; exit 1; }
grep -E "^\[setup\] (ROS|done|colcon|installing|workspace)" /tmp/soft_quad-setup.$$.log || true
rm -f /tmp/soft_quad-setup.$$.log
# shellcheck source=env.sh
source scripts/env.sh
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
export MPLBACKEND=Agg
exec python -m pytest -n "${SOFT_QUAD_TEST_WORKERS:-2}" "$@"
