#!/usr/bin/env bash
# Regenerate requirements.lock, the exact versions (with their SHA-256 hashes) that scripts/setup.sh
# installs: `bash scripts/lock.sh`. Run it after changing requirements*.txt or setup.py's
# install_requires / extras_require (test/test_lock.py fails until you do), and commit the lock.
#
# It resolves every requirements*.txt plus setup.py with all its extras ([ray]) for CPython 3.11 on
# Linux x86_64 (manylinux_2_28) with uv's `uv pip compile --generate-hashes` (uv pinned below, installed
# once into a cache folder with pip), against PyPI. Versions already in the lock are kept when they
# still satisfy the requirements, so adding one pin changes only what it needs; pass `--upgrade` (or
# `--upgrade-package NAME`) to move to the newest allowed versions. Needs the network; ~10 s warm.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
python="${PYTHON:-python3}"
# uv 0.13.15, pinned: a new uv may format the lock differently, which would rewrite it without cause.
uv_version="0.13.15"
tools="${CAR_LOCK_TOOLS:-${XDG_CACHE_HOME:-$HOME/.cache}/car_like_robot/uv-$uv_version}"
if [ ! -x "$tools/bin/uv" ]; then
  echo "[lock] installing uv==$uv_version into $tools" >&2
  "$python" -m venv "$tools"
  "$tools/bin/python" -m pip install --quiet "uv==$uv_version"
fi

cd "$root"
mapfile -t reqs < <(ls requirements*.txt | LC_ALL=C sort)
inputs_hash="$("$python" scripts/lock_inputs.py "$root")"
out="requirements.lock"
tmp="$(mktemp "$root/.requirements.lock.XXXXXX")"
trap 'rm -f "$tmp"' EXIT
# Start from the current lock so its versions are kept as preferences (uv reads the output file).
[ -f "$out" ] && cp "$out" "$tmp"
"$tools/bin/uv" pip compile --quiet --generate-hashes --python-version 3.11 \
  --python-platform x86_64-manylinux_2_28 --all-extras --custom-compile-command "bash scripts/lock.sh" \
  "$@" "${reqs[@]}" setup.py -o "$tmp"
{
  head -n 2 "$tmp"
  echo "# For CPython 3.11 on Linux x86_64; inputs: ${reqs[*]}, setup.py (install_requires, all extras)."
  echo "# scripts/setup.sh installs it with \`pip install --require-hashes -r requirements.lock\`."
  echo "# inputs-sha256: $inputs_hash"
  tail -n +3 "$tmp" | grep -v -E '^# (For CPython|scripts/setup.sh installs|inputs-sha256:)'
} > "$out"
count="$(grep -c -E '^[A-Za-z0-9]' "$out")"
echo "[lock] wrote $out: $count packages, inputs-sha256 $inputs_hash" >&2
