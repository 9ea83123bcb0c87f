# Sourced by run.sh, test.sh and reproduce.sh: run scripts/setup.sh (a no-op
# well under a second when nothing changed; the whole set-up on a fresh
# clone), show only its summary lines, the full log on failure; then source
# scripts/env.sh.
_sq_log=$(mktemp "${TMPDIR:-/tmp}/soft_quad-setup.XXXXXX")
if ! bash "$ROOT/scripts/setup.sh" >"$_sq_log" 2>&1; then
  cat "$_sq_log" >&2
  rm -f "$_sq_log"
  exit 1
fi
grep -E "^\[setup\] (ROS|done|colcon|installing|workspace)" "$_sq_log" >&2 || true
rm -f "$_sq_log"
unset _sq_log
# shellcheck source=env.sh
source "$ROOT/scripts/env.sh"
