#!/usr/bin/env bash
# Run the paper's experiments (Tables VI-X) in simulation and write
# REPRODUCTION.md with the paper's numbers and ours side by side.
#   scripts/reproduce.sh            # full: 10 s trials, every case
#   scripts/reproduce.sh --quick    # short trials, few cases (pipeline check)
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
bash scripts/setup.sh >/tmp/soft_quad-setup.$$.log 2>&1 || { cat /tmp/soft_quad-setup.$$.log >&2; exit 1; }
rm -f /tmp/soft_quad-setup.$$.log
# shellcheck source=env.sh
source scripts/env.sh
exec "$ROOT/ws/install/soft_quad_bringup/lib/soft_quad_bringup/reproduce" "$@"
