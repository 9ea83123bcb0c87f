# Source this file (bash) to use the soft_quad workspace in a shell:
#   source scripts/env.sh
# It activates .venv, points ROS at /opt/ros/jazzy or at the PyPI wheels in
# .venv (whichever scripts/setup.sh used), and sources ws/install/setup.bash.
# The ROS setup files reference unset variables: relax nounset while sourcing.
case $- in *u*) _sq_nounset=1; set +u ;; *) _sq_nounset= ;; esac
_sq_root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
if [ -f /opt/ros/jazzy/setup.bash ] && [ "${SOFT_QUAD_USE_WHEELS:-0}" != 1 ]; then
  # shellcheck disable=SC1091
  source /opt/ros/jazzy/setup.bash
fi
if [ -f "$_sq_root/.venv/bin/activate" ]; then
  # shellcheck disable=SC1091
  source "$_sq_root/.venv/bin/activate"
fi
if [ ! -f /opt/ros/jazzy/setup.bash ] || [ "${SOFT_QUAD_USE_WHEELS:-0}" = 1 ]; then
  # ROS from the PyPI wheels: the ament resource index and CMake packages live
  # in the venv prefix.
  export AMENT_PREFIX_PATH="$_sq_root/.venv${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}"
  export CMAKE_PREFIX_PATH="$_sq_root/.venv${CMAKE_PREFIX_PATH:+:$CMAKE_PREFIX_PATH}"
fi
export RMW_IMPLEMENTATION="${RMW_IMPLEMENTATION:-rmw_fastrtps_cpp}"

if [ -z "${SOFT_QUAD_ENV_NO_WS:-}" ] && [ -f "$_sq_root/ws/install/setup.bash" ]; then
  # shellcheck disable=SC1091
  source "$_sq_root/ws/install/setup.bash"
fi
# The offline command-line tools (analysis, sweeps, the sim's `soft_quad_sim urdf`) on PATH; the nodes are
# started with `ros2 run` on a full install, or scripts/run.sh here.
for _sq_tool in soft_quad_analysis soft_quad_sweep soft_quad_sim; do
  _sq_dir="$_sq_root/ws/install/$_sq_tool/lib/$_sq_tool"
  case ":$PATH:" in *":$_sq_dir:"*) ;; *) [ -d "$_sq_dir" ] && export PATH="$_sq_dir:$PATH" ;; esac
done
unset _sq_tool _sq_dir
export SOFT_QUAD_ROOT="$_sq_root"
[ -n "$_sq_nounset" ] && set -u
unset _sq_root _sq_nounset
