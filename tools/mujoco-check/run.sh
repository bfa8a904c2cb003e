#!/usr/bin/env bash
# The MuJoCo cross-check of the twin (issue 14): installs MuJoCo from PyPI into a local virtual
# environment, runs the cases on the twin (sim example `mujoco_twin`), exports the model with
# `lipbench model export --mjcf` (checked identical to what the cases ran on), and replays every
# case in MuJoCo (check.py). Exit 0 within tolerances, 1 past them, 2 on bad input, 3 when
# MuJoCo cannot be installed (never a silent skip).
#
#   tools/mujoco-check/run.sh [CASE…]      default: s1 fast hold
#   OUT=dir to choose the output directory (default target/mujoco-check), MUJOCO_CHECK_VENV the
#   virtual environment (default target/mujoco-check/venv).
set -euo pipefail
cd "$(dirname "$0")/../.."

MUJOCO_VERSION=4.1.0 # the newest on PyPI when written (pip index versions mujoco)
out=$(realpath -m "${OUT:-target/mujoco-check}") # absolute: check.py reads each case from inside it
venv=${MUJOCO_CHECK_VENV:-target/mujoco-check/venv}
cases=("$@")
[ ${#cases[@]} -gt 0 ] || cases=(s1 fast hold)

if ! "$venv/bin/python" -c "import mujoco, numpy, sys; sys.exit(mujoco.__version__ != '$MUJOCO_VERSION')" 2>/dev/null; then
  echo "mujoco-check: installing mujoco==$MUJOCO_VERSION and numpy from PyPI into $venv"
  rm -rf "$venv"
  if ! python3 -m venv "$venv"; then
    echo "error: mujoco-check: cannot create a Python virtual environment (python3 -m venv; on Debian: apt-get install python3-venv)" >&2
    exit 3
  fi
  if ! "$venv/bin/pip" install --quiet --disable-pip-version-check "mujoco==$MUJOCO_VERSION" numpy; then
    echo "error: mujoco-check: cannot install mujoco==$MUJOCO_VERSION from PyPI (is the registry reachable?); the MuJoCo cross-check did NOT run" >&2
    exit 3
  fi
fi

mkdir -p "$out"
cargo run --quiet -p sim --example mujoco_twin -- --out "$out" "${cases[@]}"
cargo run --quiet -- model export --mjcf --out "$out/head14.xml"
for c in "${cases[@]}"; do
  if [ -f "$out/$c/model.xml" ]; then
    cmp -s "$out/head14.xml" "$out/$c/model.xml" || {
      echo "error: mujoco-check: lipbench model export differs from the model $c ran on" >&2
      exit 1
    }
  fi
done
args=()
for c in "${cases[@]}"; do
  if [ "$c" = hold ]; then args+=(--hold "$out/hold"); else args+=("$out/$c"); fi
done
"$venv/bin/python" tools/mujoco-check/check.py "${args[@]}"
