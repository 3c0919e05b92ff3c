#!/usr/bin/env bash
# The main job: set up, then run the default scenario end to end over ROS 2 (simulator, planner,
# controller and recorder as separate processes), leaving the bag, metrics and figures in
# runs/default/. Extra arguments go to `car run` (e.g. --out DIR, --set key=value).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bash "$root/scripts/setup.sh"
source "$root/scripts/env.sh"
cd "$root"
exec car run default --out "${CAR_OUT:-runs/default}" --force "$@"
