#!/usr/bin/env bash
# Run every shipped path_circle_* and park_* scenario headless and compare them with `car compare`:
# runs/baselines/{circle_ideal,circle_realistic,park}/ (compare.md, compare.json, two PNG figures).
# Usage: bash scripts/compare_baselines.sh [OUT_DIR]   (about a minute per ten runs)
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bash "$root/scripts/setup.sh"
source "$root/scripts/env.sh"
cd "$root"
out="${1:-runs/baselines}"
mkdir -p "$out/runs"
for f in config/scenarios/path_circle_*.yaml config/scenarios/park_*.yaml; do
  name="$(basename "$f" .yaml)"
  echo "[baselines] $name" >&2
  car run "$name" --headless --no-figures --force --out "$out/runs/$name" > "$out/runs/$name.log" 2>&1 \
    || { echo "[baselines] $name failed: see $out/runs/$name.log" >&2; exit 1; }
done
compare() { car compare "$@" > /dev/null; }
compare $(ls -d "$out"/runs/path_circle_*/ | grep -v _realistic/) --out "$out/circle_ideal"
compare $(ls -d "$out"/runs/path_circle_*_realistic/) --out "$out/circle_realistic"
compare $(ls -d "$out"/runs/park_*/) --out "$out/park"
cat "$out/circle_ideal/compare.md" "$out/circle_realistic/compare.md" "$out/park/compare.md"
