#!/usr/bin/env bash
# SIGKILL in the middle of writing a checkpoint never leaves a broken checkpoint.h5: a run
# that writes a checkpoint at every step (output.checkpoint_interval shorter than dt, so the
# run spends most of its time writing) is killed with kill -9 at a random moment, on 1 rank
# and (killing every rank process) on 2 ranks. A leftover checkpoint.h5.tmp shows the kill
# came mid-write; checkpoint.h5 must then still read and continue: `sbdem run --restart`
# runs 5 more steps from it and exits 0. At least two kills must land mid-write.
set -uo pipefail
: "${SBDEM_BIN:?}" "${SBDEM_MPIRUN:?}" "${SBDEM_SOURCE_DIR:?}"
fail() { echo "FAIL: $*" >&2; exit 1; }
command -v h5dump >/dev/null || fail "h5dump not found (Debian package hdf5-tools)"
scene="$SBDEM_SOURCE_DIR/inputs/verify_bed.toml"
opts=(--quiet --set output.checkpoint_interval=1e-6 --set output.snapshot_interval=0
      --set 'parallel.decomposition="metis"')

# Waits until DIR/checkpoint.h5 exists (the run is writing), then sleeps 0.2-1.0 s.
wait_for_checkpoints() {
  for _ in $(seq 200); do [[ -f "$1/checkpoint.h5" ]] && break; sleep 0.05; done
  sleep "0.$((RANDOM % 9 + 2))"
}

# Every process below PID (children first, then theirs), one per line.
descendants() {
  local child
  for child in $(pgrep -P "$1"); do
    echo "$child"
    descendants "$child"
  done
}

mid_write=0
for attempt in 1 2 3 4 5 6 7 8; do
  np=$((attempt % 2 + 1))
  dir=kill$attempt
  rm -rf "$dir"
  "$SBDEM_MPIRUN" -np $np "$SBDEM_BIN" run "$scene" --out "$dir" "${opts[@]}" &
  launcher=$!
  wait_for_checkpoints "$dir"
  ranks=$(descendants "$launcher")  # mpirun and the ranks below the wrapper
  [[ -z "$ranks" ]] && ranks=$launcher
  # shellcheck disable=SC2086  # one pid per word
  kill -9 $ranks 2>/dev/null
  kill -9 "$launcher" 2>/dev/null
  wait "$launcher" 2>/dev/null
  [[ -f "$dir/checkpoint.h5" ]] || fail "attempt $attempt ($np ranks): no checkpoint.h5 after kill -9"
  during=no
  [[ -f "$dir/checkpoint.h5.tmp" ]] && during=yes mid_write=$((mid_write + 1))
  step=$(h5dump -a /run/step "$dir/checkpoint.h5" 2>&1 | awk '/\(0\)/{print $2}')
  [[ -n "$step" ]] || fail "attempt $attempt: $dir/checkpoint.h5 is unreadable after kill -9"
  out=$("$SBDEM_BIN" run "$scene" --restart "$dir/checkpoint.h5" "${opts[@]}" \
        --set time.steps=$((step + 5)) --set output.checkpoint_interval=0 2>&1) ||
    fail "attempt $attempt ($np ranks, killed after step $step, mid-write: $during): restart failed: $out"
  grep -q "\"steps\": $((step + 5))," "$dir/run.json" || fail "attempt $attempt: restart did not run to step $((step + 5))"
  echo "  attempt $attempt: $np rank(s), killed after step $step, mid-write: $during; restart ok"
  [[ $mid_write -ge 2 ]] && break
done
[[ $mid_write -ge 2 ]] || fail "only $mid_write of the kills landed mid-write (checkpoint.h5.tmp present)"
echo "restart_sigkill: ok ($mid_write kills mid-write)"
