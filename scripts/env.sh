# Source this file to use the project's environment: `source scripts/env.sh`.
_car_root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
_car_venv="${CAR_VENV:-$_car_root/.venv}"
export PATH="$_car_venv/bin:$PATH"
# ament_index_python finds the message packages in <venv>/share.
export AMENT_PREFIX_PATH="$_car_venv${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}"
# Keep DDS discovery on this machine.
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
export MPLBACKEND="${MPLBACKEND:-Agg}"
unset _car_root _car_venv
