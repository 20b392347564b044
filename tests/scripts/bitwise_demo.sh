#!/usr/bin/env bash
# The demo scene (inputs/demo.toml), shortened to a few thousand steps (settling, gluing,
# shear with friction), on 1, 2, 3 and 4 ranks with sectors and on 2 and 3 ranks with METIS:
# every run's final particle state (positions, velocities, angular velocities, radii, ids by
# global id) must be bitwise identical to the single-rank run. (Springs are compared by the
# MPI test mpi_bitwise; here the whole command line path is exercised.)
set -euo pipefail
: "${SBDEM_BIN:?}" "${SBDEM_MPIRUN:?}" "${SBDEM_SOURCE_DIR:?}"
work=$(mktemp -d "${TMPDIR:-/tmp}/sbdem_bitwise.XXXXXX")
trap 'rm -rf "$work"' EXIT
scene="$SBDEM_SOURCE_DIR/inputs/demo.toml"
short=(--set time.steps=400 --set preparation.settle_max=0.03 --set preparation.allow_unsettled=true
       --set output.snapshot_interval=0 --quiet)
run() {  # name ranks decomposition
  "$SBDEM_MPIRUN" -np "$2" "$SBDEM_BIN" run "$scene" --out "$work/$1" "${short[@]}" \
    --set "parallel.decomposition=\"$3\"" > "$work/$1.log" 2>&1 || { cat "$work/$1.log"; exit 1; }
}
run s1 1 sectors
for n in 2 3 4; do run "s$n" "$n" sectors; done
for n in 2 3; do run "m$n" "$n" metis; done
/usr/bin/python3 - "$work" <<'PY'
import sys, h5py, numpy as np
work = sys.argv[1]
fields = ["position", "velocity", "angular_velocity", "radius", "id"]
def final(name):
    with h5py.File(f"{work}/{name}/particles.h5", "r") as f:
        P = f["particles/all"]
        return {k: P[k + "/value"][-1] for k in fields}, int(P["position/step"][-1])
ref, ref_step = final("s1")
bad = 0
for name in ["s2", "s3", "s4", "m2", "m3"]:
    got, step = final(name)
    same = step == ref_step and all(np.array_equal(ref[k].view(np.uint8), got[k].view(np.uint8)) for k in fields)
    print(f"{name}: step {step}, {'bitwise identical' if same else 'DIFFERENT'} to s1 ({len(ref['id'])} particles)")
    bad += not same
sys.exit(1 if bad else 0)
PY
echo "bitwise_demo: passed"
