#!/usr/bin/env bash
# A full disk on 1 and 2 ranks (issue 31): the output directory on a 3 MiB tmpfs fills while a
# checkpoint is written. Every rank must learn of the failed write before the next collective
# (before, rank 0 waited in H5Fclose while rank 1 waited in H5Dwrite, for ever): the job ends
# within seconds with exit 1, a message naming the file and the cause, no checkpoint.h5.tmp
# left, the last good checkpoint readable, and run.json saying why (it fits once the .tmp is
# gone). Needs root and tmpfs mounts; elsewhere it says "skipped" and passes.
set -uo pipefail
: "${SBDEM_BIN:?}" "${SBDEM_MPIRUN:?}" "${SBDEM_SOURCE_DIR:?}"
fail() { echo "full_disk: FAILED: $*"; exit 1; }
mnt=$(mktemp -d "${TMPDIR:-/tmp}/sbdem_full.XXXXXX")
cleanup() { umount "$mnt" 2>/dev/null; rmdir "$mnt" 2>/dev/null; }
trap cleanup EXIT
if [[ $(id -u) != 0 ]] || ! mount -t tmpfs -o size=3m tmpfs "$mnt" 2>/dev/null; then
  echo "full_disk: skipped (cannot mount a tmpfs here: needs root)"; exit 0
fi
scene="$SBDEM_SOURCE_DIR/tests/data/hostile_tiny.toml"
long=(--set time.rotation_degrees=180 --set time.spinup_degrees=3 --set output.checkpoint_interval=0.05 --quiet)
for np in 1 2; do
  rm -rf "${mnt:?}"/*
  start=$(date +%s)
  timeout 240 "$SBDEM_MPIRUN" -np "$np" "$SBDEM_BIN" run "$scene" --out "$mnt/run" "${long[@]}" > "$mnt/../full$np.log" 2>&1
  code=$?; secs=$(( $(date +%s) - start ))
  log="$mnt/../full$np.log"
  [[ $code == 124 ]] && fail "$np rank(s): still running after 240 s (deadlock): $(tail -3 "$log")"
  [[ $code == 1 ]] || fail "$np rank(s): exit $code (expected 1): $(tail -3 "$log")"
  grep -qE "checkpoint.h5.tmp: (HDF5 could not write|not written)" "$log" || fail "$np rank(s): no message naming the file: $(tail -3 "$log")"
  grep -q "no space left on the device" "$log" || fail "$np rank(s): the message does not name the cause"
  grep -q "MPI_ABORT" "$log" && fail "$np rank(s): the job was aborted instead of ending with exit 1"
  [[ -e "$mnt/run/checkpoint.h5.tmp" ]] && fail "$np rank(s): checkpoint.h5.tmp left behind"
  /usr/bin/python3 - "$mnt/run" <<'PY' || fail "$np rank(s): checkpoint or run.json not as expected"
import json, sys, h5py
d = sys.argv[1]
with h5py.File(d + "/checkpoint.h5", "r") as f:
    step = int(f["run"].attrs["step"])
j = json.load(open(d + "/run.json"))
assert j["exit_status"] == 1 and not j["completed"] and "no space left" in j["failed"], j.get("failed")
assert j["last_good_checkpoint"]["step"] == step, (j["last_good_checkpoint"], step)
print(f"  checkpoint.h5 readable at step {step}; run.json: {j['failed'][:90]}...")
PY
  echo "full_disk: $np rank(s): exit 1 after $secs s, message and run.json name the full disk"
  (( secs < 200 )) || fail "$np rank(s): took $secs s"
done
rm -f "$mnt"/../full[12].log
echo "full_disk: passed"
