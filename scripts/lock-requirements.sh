#!/usr/bin/env bash
# Regenerate requirements.lock from requirements.in in a throw-away venv.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
tmp=$(mktemp -d)
python3 -m venv "$tmp/venv"
"$tmp/venv/bin/pip" install --quiet --upgrade pip
"$tmp/venv/bin/pip" install --quiet -r "$ROOT/requirements.in"
"$tmp/venv/bin/python" "$ROOT/scripts/freeze_requirements.py" > "$ROOT/requirements.lock"
rm -rf "$tmp"
echo "wrote $ROOT/requirements.lock"
