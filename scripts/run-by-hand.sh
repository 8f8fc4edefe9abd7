#!/usr/bin/env bash
# Starts the four component processes of one run by hand, one by one, with the same run id —
# what `inhand run` does for you. Any extra arguments (--object, --motion, --pos-noise,
# --force-noise, --seed, --config) go to every component.
#
#   scripts/run-by-hand.sh --object sphere --motion rotate-y
#
# Each binary can equally be started in its own terminal:
#   target/release/inhand-recorder   --run-id demo --out runs/demo
#   target/release/inhand-controller --run-id demo
#   target/release/inhand-noise      --run-id demo
#   target/release/inhand-sim-rapier --run-id demo
# They wait for each other, in any order, for --startup-timeout-ms (20 s by default).
# SIM=mujoco starts the Rust MuJoCo simulator instead (target/release/inhand-sim-mujoco, built
# with MuJoCo: see scripts/setup-mujoco.sh). SIM=pybullet or SIM=mujoco-py puts the Python
# bridge's engine in the simulator's place (after `bash scripts/setup-bridge.sh`):
#   bridge-pybullet/.venv/bin/python -m bridge_pybullet --sim mujoco-py --run-id demo --inhand target/release/inhand
set -euo pipefail
cd "$(dirname "$0")/.."
BIN=${INHAND_BIN:-target/release}
[ -x "$BIN/inhand-sim-rapier" ] || cargo build --release --workspace --bins
RUN_ID=${RUN_ID:-hand$$}
OUT=${OUT:-runs/$RUN_ID}
SIM=${SIM:-rapier}
COMMON=(--run-id "$RUN_ID" --out "$OUT" --sim "$SIM" "$@")

pids=()
for component in inhand-recorder inhand-controller inhand-noise; do
  "$BIN/$component" "${COMMON[@]}" &
  pids+=("$!")
  echo "started $component (pid $!) in run $RUN_ID"
done
if [ "$SIM" = pybullet ] || [ "$SIM" = mujoco-py ]; then
  [ -x bridge-pybullet/.venv/bin/python ] || bash scripts/setup-bridge.sh
  bridge-pybullet/.venv/bin/python -m bridge_pybullet "${COMMON[@]}" --inhand "$BIN/inhand" &
  echo "started the bridge, --sim $SIM (pid $!) in run $RUN_ID"
elif [ "$SIM" = mujoco ]; then
  "$BIN/inhand-sim-mujoco" "${COMMON[@]}" &
  echo "started inhand-sim-mujoco (pid $!) in run $RUN_ID"
else
  "$BIN/inhand-sim-rapier" "${COMMON[@]}" &
  echo "started inhand-sim-rapier (pid $!) in run $RUN_ID"
fi
pids+=("$!")

status=0
for pid in "${pids[@]}"; do
  wait "$pid" || status=$?
done
if [ "$status" -eq 0 ]; then
  echo "run $RUN_ID done: $OUT/summary.json"
  cat "$OUT/summary.json"
else
  echo "run $RUN_ID failed (exit $status): see the errors above" >&2
fi
exit "$status"
