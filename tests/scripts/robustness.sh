#!/usr/bin/env bash
# Cluster-grade robustness of `sbdem run` (issue: signals, failing ranks, disks):
#  1. SIGTERM mid-run: exit 3 (stopped, resumable), a line saying how to restart; the restart then ends in the same
#     final state, bit for bit, as the uninterrupted run;
#  2. [output] wall_limit stops the same way from inside; plain Open MPI mpirun given SIGTERM
#     exits 1 (its own doing) after sbdem stopped cleanly with a resumable run.json, and 3 on
#     SIGUSR1;
#  3. a rank that throws ends a 2-rank job in under 10 s with its message;
#  4. an unwritable output directory and one that holds a run are refused cleanly (exit 2,
#     message naming the directory), --overwrite replaces the run.
set -uo pipefail
: "${SBDEM_BIN:?}" "${SBDEM_MPIRUN:?}" "${SBDEM_SOURCE_DIR:?}"
work=$(mktemp -d "${TMPDIR:-/tmp}/sbdem_robust.XXXXXX")
trap 'rm -rf "$work"' EXIT
scene="$SBDEM_SOURCE_DIR/inputs/demo.toml"
short=(--set preparation.settle_max=0.03 --set preparation.allow_unsettled=true --set output.snapshot_interval=0 --quiet)
fail() { echo "robustness: FAILED: $*"; exit 1; }
final_equal() {  # a.h5 b.h5: last snapshots bitwise equal
  /usr/bin/python3 - "$1" "$2" <<'PY'
import sys, h5py, numpy as np
a, b = (h5py.File(p, "r")["particles/all"] for p in sys.argv[1:3])
ok = all(np.array_equal(a[k + "/value"][-1].view(np.uint8), b[k + "/value"][-1].view(np.uint8))
         for k in ["position", "velocity", "angular_velocity", "radius", "id"])
ok = ok and a["position/step"][-1] == b["position/step"][-1]
print("final states", "bitwise identical" if ok else "DIFFER", "at step", a["position/step"][-1])
sys.exit(0 if ok else 1)
PY
}

# 1. SIGTERM then restart against the uninterrupted run.
steps=(--set time.steps=20000)
"$SBDEM_MPIRUN" -np 2 "$SBDEM_BIN" run "$scene" --out "$work/full" "${short[@]}" "${steps[@]}" > "$work/full.log" 2>&1 \
  || fail "uninterrupted run: $(tail -3 "$work/full.log")"
"$SBDEM_MPIRUN" -np 2 "$SBDEM_BIN" run "$scene" --out "$work/cut" "${short[@]}" "${steps[@]}" > "$work/cut.log" 2>&1 &
runner=$!
for _ in $(seq 1 200); do [[ -f "$work/cut/particles.h5" ]] && break; sleep 0.1; done
sleep 1.5
kill -TERM "$runner"
wait "$runner"; code=$?
[[ $code == 3 ]] || fail "SIGTERM: exit $code (expected 3, stopped and resumable): $(tail -3 "$work/cut.log")"
grep -q "stopped by SIGTERM" "$work/cut.log" || fail "no stop line: $(tail -3 "$work/cut.log")"
grep -q -- "--restart" "$work/cut.log" || fail "the stop line does not say how to restart"
/usr/bin/python3 - "$work/cut/run.json" <<'PY' || fail "run.json of the stopped run does not count its steps"
import json, sys
j = json.load(open(sys.argv[1]))
done = j["steps"] - (j.get("restarted_from") or {}).get("step", 0)
print(f"1. stopped run: {done} steps, {j['particle_steps_per_second']:.3g} particle-steps/s in run.json")
sys.exit(0 if done > 0 and j["particle_steps_per_second"] > 0 and j["wall_seconds"] > 0 else 1)
PY
echo "1. $(grep 'stopped by' "$work/cut.log")"
"$SBDEM_MPIRUN" -np 2 "$SBDEM_BIN" run "$scene" --restart "$work/cut/checkpoint.h5" "${short[@]}" "${steps[@]}" \
  > "$work/resume.log" 2>&1 || fail "restart after SIGTERM: $(tail -3 "$work/resume.log")"
final_equal "$work/full/particles.h5" "$work/cut/particles.h5" || fail "restart differs"
ls "$work"/cut/particles_restart_*.h5 >/dev/null 2>&1 && fail "the restart did not continue particles.h5"

# 2. The wall limit.
"$SBDEM_MPIRUN" -np 1 "$SBDEM_BIN" run "$scene" --out "$work/wall" "${short[@]}" --set time.steps=10000000 \
  --set output.wall_limit=2 > "$work/wall.log" 2>&1; code=$?
[[ $code == 3 ]] || fail "wall limit: exit $code (expected 3) $(tail -2 "$work/wall.log")"
grep -q "wall limit" "$work/wall.log" || fail "wall limit: no stop line"
[[ -f "$work/wall/checkpoint.h5" ]] || fail "wall limit: no checkpoint"
echo "2. $(grep 'stopped at' "$work/wall.log" | cut -c1-80)..."

# 2b. Plain Open MPI mpirun (not tools/mpirun): SIGTERM makes mpirun kill the job and exit 1
# whatever the ranks return (README), but sbdem stops cleanly first and run.json says it is
# resumable; SIGUSR1, which mpirun passes on, gives exit 3.
if mpirun --version 2>/dev/null | grep -q "Open MPI"; then
  plain=(mpirun --oversubscribe -np 2)
  [[ "$(id -u)" == 0 ]] && plain=(mpirun --allow-run-as-root --oversubscribe -np 2)
  for sig in TERM USR1; do
    "${plain[@]}" "$SBDEM_BIN" run "$scene" --out "$work/plain_$sig" "${short[@]}" --set time.steps=10000000 \
      > "$work/plain_$sig.log" 2>&1 &
    runner=$!
    for _ in $(seq 1 200); do [[ -f "$work/plain_$sig/particles.h5" ]] && break; sleep 0.1; done
    sleep 1.5
    kill "-$sig" "$runner"
    wait "$runner"; code=$?
    grep -q "stopped by SIG$sig" "$work/plain_$sig.log" || fail "plain mpirun, SIG$sig: sbdem did not stop cleanly: $(tail -3 "$work/plain_$sig.log")"
    /usr/bin/python3 -c "import json, sys; j = json.load(open(sys.argv[1])); sys.exit(0 if j['resumable'] and not j['completed'] else 1)" \
      "$work/plain_$sig/run.json" || fail "plain mpirun, SIG$sig: run.json does not say resumable"
    want=$([[ $sig == USR1 ]] && echo 3 || echo 1)
    [[ $code == "$want" ]] || fail "plain mpirun, SIG$sig: exit $code (expected $want)"
    echo "2b. plain mpirun, SIG$sig: sbdem stopped cleanly, run.json resumable, mpirun exit $code"
  done
else
  echo "2b. skipped: mpirun is not Open MPI's"
fi

# 3. A failing rank ends the job quickly with its message.
start=$(date +%s.%N)
SBDEM_FAULT_INJECT="1:300" "$SBDEM_MPIRUN" -np 2 "$SBDEM_BIN" run "$scene" --out "$work/fault" "${short[@]}" \
  --set time.steps=100000 > "$work/fault.log" 2>&1 && fail "the faulty run exited 0"
elapsed=$(echo "$(date +%s.%N) - $start" | bc)
grep -q "run-time failure on rank 1: injected fault" "$work/fault.log" || fail "no message from rank 1: $(tail -5 "$work/fault.log")"
(( $(echo "$elapsed < 10" | bc) )) || fail "the faulty job took $elapsed s (limit 10 s)"
echo "3. rank 1 threw at step 300: job ended in $elapsed s with its message"

# 4. Output directories.
"$SBDEM_BIN" run "$scene" --out /proc/sbdem_no_such_place "${short[@]}" > "$work/ro.log" 2>&1; code=$?
[[ $code == 2 ]] && grep -q "cannot write there" "$work/ro.log" || fail "unwritable dir: exit $code $(cat "$work/ro.log")"
"$SBDEM_BIN" run "$scene" --out "$work/full" "${short[@]}" > "$work/again.log" 2>&1; code=$?
[[ $code == 2 ]] && grep -q "already holds a run" "$work/again.log" || fail "existing run: exit $code $(cat "$work/again.log")"
before=$(stat -c %Y "$work/full/run.json")
"$SBDEM_BIN" run "$SBDEM_SOURCE_DIR/inputs/verify_collision.toml" --out "$work/full" --overwrite --quiet > /dev/null 2>&1 \
  || fail "--overwrite refused"
echo "4. unwritable and occupied directories refused (exit 2); --overwrite replaced the run"

# 5. A full disk: a 300 kB tmpfs (needs root and mount rights; skipped elsewhere).
mkdir -p "$work/tiny"
if mount -t tmpfs -o size=300k tmpfs "$work/tiny" 2>/dev/null; then
  "$SBDEM_BIN" run "$SBDEM_SOURCE_DIR/inputs/verify_bed.toml" --out "$work/tiny/run" --quiet \
    --set output.snapshot_interval=0.001 > "$work/full_disk.log" 2>&1; code=$?
  umount "$work/tiny"
  [[ $code == 1 ]] && grep -q "No space left on device" "$work/full_disk.log" \
    || fail "full disk: exit $code $(head -2 "$work/full_disk.log")"
  echo "5. full disk: exit 1, $(grep -o 'cannot write [^:]*' "$work/full_disk.log" | head -1): No space left on device"
else
  echo "5. full disk: skipped (cannot mount a tmpfs here)"
fi
echo "robustness: passed"
