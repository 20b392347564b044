#!/usr/bin/env bash
# The hostile trial's input and restart cases (issue 31), on the small cell of
# tests/data/hostile_tiny.toml (about a second a run, 1 rank; the restarts on 2):
#  1. a restart that would mix two averaging windows (start_degrees, interval, wall_margin
#     changed after samples were taken) is refused with exit 2 saying how to start a new
#     window; --new-window does so and fields.h5 says so; --new-window without --restart is
#     refused; an override a restart would ignore is never recorded as applied;
#  2. a restart whose run ends before the checkpoint's step is refused (it used to end at once,
#     "completed");
#  3. step counts that overflow (time.steps = 9223372036854775000, a huge rotation) are refused
#     (they used to end "done" after 0 steps);
#  4. a LAMMPS data file with coincident atoms, or an id twice, is refused at check naming
#     the atoms (the run used to exit 1 blaming soft contacts);
#  5. run.json's errors.max_overlap_over_mean_diameter is the peak of the shear phase, at least
#     the overlap the run warned of (it used to be the final one);
#  6. fields.h5 carries a checksum (root attribute checksum_crc32) that the tools' reader
#     verifies: the file as written passes, one flipped bit in a field is caught;
#  7. validity checks physics: the demo cell at g = 1e-3 with allow_unsettled (a bed that never
#     settled) has no valid bin (they used to pass with p ~ 1e-20 Pa, mu = sqrt(3) and errors
#     0) and run.json has no band centre; the run warns that no bin is valid; a cell whose
#     particles are all glued says so;
#  8. sideways gravity in a periodic wedge is refused naming gravity.g; a junk scene's control
#     bytes are shown as \xNN, never sent raw to the terminal;
#  9. a SIGTERM while the averages' glued shells are closed (a long loop for fine bins: the
#     trial's run spent over 15 minutes there, deaf to SIGTERM) stops the run within a second,
#     exit 3, run.json resumable.
set -uo pipefail
: "${SBDEM_BIN:?}" "${SBDEM_MPIRUN:?}" "${SBDEM_SOURCE_DIR:?}"
work=$(mktemp -d "${TMPDIR:-/tmp}/sbdem_hostile.XXXXXX")
trap 'rm -rf "$work"' EXIT
cd "$work" || exit 1
scene="$SBDEM_SOURCE_DIR/tests/data/hostile_tiny.toml"
fail() { echo "hostile_inputs: FAILED: $*"; exit 1; }
expect() {  # expect CODE PATTERN LOG: the exit code and a line of the log
  [[ $1 == "$4" ]] || fail "$3: exit $4 (expected $1): $(tail -2 "$3")"
  grep -q -- "$2" "$3" || fail "$3: no '$2' in: $(tail -2 "$3")"
}

"$SBDEM_BIN" run "$scene" --out base > base.log 2>&1 || fail "base run: $(tail -3 base.log)"
ck=base/checkpoint.h5
longer=(--set time.rotation_degrees=30)

# 1. The window keys.
for kv in averaging.start_degrees=10 averaging.interval=0.004 averaging.wall_margin=0.003; do
  "$SBDEM_MPIRUN" -np 2 "$SBDEM_BIN" run "$scene" --restart $ck "${longer[@]}" --set "$kv" --quiet > w.log 2>&1
  expect 2 "${kv%%=*} is .* whose fields already hold .* samples: a restart cannot change the averaging window" w.log $?
  grep -q -- "--new-window --out NEW_DIR" w.log || fail "$kv: the refusal does not say how to start a new window"
done
echo "1. window changes after samples refused (start_degrees, interval, wall_margin)"
"$SBDEM_MPIRUN" -np 2 "$SBDEM_BIN" run "$scene" --restart $ck "${longer[@]}" --set averaging.start_degrees=22 \
  --new-window --out fresh --quiet > nw.log 2>&1 || fail "--new-window: $(tail -3 nw.log)"
"$SBDEM_BIN" run "$scene" --new-window --out nope --quiet > nope.log 2>&1
expect 2 "--new-window: only with --restart" nope.log $?
[[ -e nope ]] && fail "--new-window without --restart wrote nope/"
/usr/bin/python3 - base fresh <<'PY' || fail "the new window's fields"
import sys, h5py
a, b = (h5py.File(d + "/fields.h5", "r") for d in sys.argv[1:3])
na, nb = int(a.attrs["n_samples"]), int(b.attrs["n_samples"])
note = b.attrs["window"]
note = note.decode() if isinstance(note, bytes) else note
assert "new window" in note and "--new-window" in note, note
assert b.attrs["window_start_s"] > a.attrs["window_end_s"], (b.attrs["window_start_s"], a.attrs["window_end_s"])
print(f"1. --new-window: {nb} samples from t = {b.attrs['window_start_s']:.4f} s (the old window held {na}); note: {note[:60]}...")
PY
# Before the first sample the window keys may change, and then they are applied.
"$SBDEM_BIN" run "$scene" --out early --set time.steps=500 > early.log 2>&1 || fail "early run: $(tail -3 early.log)"
"$SBDEM_BIN" run "$scene" --restart early/checkpoint.h5 --set time.steps=7000 \
  --set averaging.wall_margin=0.003 --quiet > early2.log 2>&1 || fail "restart before the window: $(tail -3 early2.log)"
/usr/bin/python3 - early <<'PY' || fail "wall_margin recorded but not applied"
import json, sys, h5py
with h5py.File(sys.argv[1] + "/fields.h5", "r") as f:
    used = float(f.attrs["wall_margin_m"])
j = json.load(open(sys.argv[1] + "/run.json"))
assert "wall_margin = 0.003" in j["scene_as_run"], "not recorded"
assert abs(used - 0.003) < 1e-12, f"recorded 0.003 but the fields used {used}"
print(f"1. before the window: wall_margin 0.003 recorded and used ({used})")
PY

# 2. A restart that ends before the checkpoint.
"$SBDEM_BIN" run "$scene" --restart $ck --set time.rotation_degrees=10 --quiet > short.log 2>&1
expect 2 "time.rotation_degrees 10.0 ends the shear phase after .* nothing to continue" short.log $?
echo "2. $(grep -o 'time.rotation_degrees 10.0 ends.*' short.log | cut -c1-110)"

# 3. Overflowing step counts.
"$SBDEM_BIN" check "$scene" --set time.steps=9223372036854775000 > ov.log 2>&1
expect 2 "time.steps: .* steps is more than a run can take" ov.log $?
"$SBDEM_BIN" run "$scene" --out ov --set time.rotation_degrees=1e300 > ov2.log 2>&1
expect 2 "time.rotation_degrees: .* steps is more than a run can take" ov2.log $?
[[ -e ov ]] && fail "an overflowing run wrote its directory"
echo "3. overflowing step counts refused"

# 4. Coincident atoms, an id twice.
printf 'LAMMPS data\n\n3 atoms\n1 atom types\n\nAtoms # sphere\n\n1 1 0.002 2000 0.01 0 0.005\n2 1 0.002 2000 0.02 0 0.005\n7 1 0.002 2000 0.01 0 0.005\n' > coincident.data
printf 'LAMMPS data\n\n2 atoms\n1 atom types\n\nAtoms # sphere\n\n4 1 0.002 2000 0.01 0 0.005\n4 1 0.002 2000 0.02 0 0.005\n' > twice.data
for f in coincident twice; do
  printf '[scene]\nkind = "particles"\n[particles]\nfile = "%s.data"\n[time]\nsteps = 10\n[[walls]]\nkind = "plane"\npoint = [0, 0, 0]\nnormal = [0, 0, 1]\n' "$f" > $f.toml
  "$SBDEM_BIN" check $f.toml > $f.log 2>&1; code=$?
  [[ $f == coincident ]] && expect 2 "particles.file: coincident.data: atoms 1 and 7 are coincident" $f.log $code
  [[ $f == twice ]] && expect 2 "atom id 4 appears twice" $f.log $code
done
echo "4. coincident atoms and a repeated id refused at check"

# 5. The peak overlap.
/usr/bin/python3 - base base.log <<'PY' || fail "run.json's largest overlap is not the peak"
import json, re, sys
e = json.load(open(sys.argv[1] + "/run.json"))["errors"]
warned = [float(x) for x in re.findall(r"largest overlap ([0-9.]+) %", open(sys.argv[2]).read())]
peak, final = e["max_overlap_over_mean_diameter"], e["final_overlap_over_mean_diameter"]
assert peak >= final and peak > 0, e
assert all(peak * 100 >= w for w in warned), (peak, warned)
print(f"5. peak overlap {100 * peak:.2f} % at step {e['max_overlap_step']} (warned {warned}), final {100 * final:.2f} %")
PY
# 6. The fields' checksum, written by sbdem, checked by the tools.
/usr/bin/python3 - "$SBDEM_SOURCE_DIR/tools" base <<'PY' || fail "fields.h5 checksum"
import shutil, sys, h5py, numpy as np
sys.path.insert(0, sys.argv[1])
from sbdem_tools.fields import Run, fields_checksum
d = sys.argv[2]
with h5py.File(d + "/fields.h5", "r") as f:
    stored = int(f.attrs["checksum_crc32"])
    assert stored == fields_checksum(f), (stored, fields_checksum(f))
    ds = f["fields/mu"]
    offset = ds.id.get_offset()
    assert offset is not None, "fields/mu is not contiguous"
assert Run(d).error is None, Run(d).error
shutil.copytree(d, d + "_flipped")
with open(d + "_flipped/fields.h5", "r+b") as raw:
    raw.seek(offset + 3)
    b = raw.read(1)
    raw.seek(offset + 3)
    raw.write(bytes([b[0] ^ 0x10]))
e = Run(d + "_flipped").error
assert e and "checksum mismatch" in e, f"a flipped bit in fields/mu was read silently ({e})"
print(f"6. fields.h5 checksum {stored:#010x} verified; a flipped bit is refused: {e[:90]}...")
PY
# 7. Validity that checks physics; the warnings for empty results.
"$SBDEM_BIN" run "$SBDEM_SOURCE_DIR/inputs/demo.toml" --out floating --set gravity.g=1e-3 \
  --set preparation.allow_unsettled=true --set preparation.settle_max=0.2 \
  --set time.rotation_degrees=12 --set averaging.start_degrees=6 --quiet > floating.log 2>&1 \
  || fail "the unsettled demo: $(tail -3 floating.log)"
grep -q "no bin of the .* grid is valid" floating.log || fail "no warning for a fields file without a valid bin"
/usr/bin/python3 - floating <<'PY' || fail "an unsettled bed's bins pass as valid"
import json, sys, h5py
with h5py.File(sys.argv[1] + "/fields.h5", "r") as f:
    valid = int(f["fields/valid"][()].sum())
j = json.load(open(sys.argv[1] + "/run.json"))
assert valid == 0, f"{valid} valid bins in a bed that never settled"
assert not j["errors"]["band_centre"]["found"], j["errors"]["band_centre"]
assert j["averaging_grid"]["valid_bins"] == 0
print("7. unsettled bed at g = 1e-3: 0 valid bins, no band centre in run.json")
PY
"$SBDEM_BIN" run "$scene" --out glued --set particles.count=3 --quiet > glued.log 2>&1 || fail "3 particles: $(tail -3 glued.log)"
grep -q "all 3 particles were glued to the walls" glued.log || fail "no warning for a cell without free particles"
echo "7. $(grep -o 'all 3 particles were glued[^:]*' glued.log)"
# 8. Sideways gravity in a wedge; control bytes of a junk scene.
"$SBDEM_BIN" check "$scene" --set "gravity.g=[1.0, 0.0, -9.81]" > side.log 2>&1
expect 2 "gravity.g: \[1, 0, -9.81\] has a horizontal part, which a periodic wedge" side.log $?
printf '[scene]\nkind = "split_bottom"\n\001\033[31mjunk\007 = 3\n' > junk.toml
"$SBDEM_BIN" check junk.toml > junk.log 2>&1
expect 2 'x01\\x1b\[31mjunk\\x07' junk.log $?
LC_ALL=C grep -q $'[\001\033\007]' junk.log && fail "raw control bytes of the scene reached the terminal"
echo "8. sideways gravity refused; control bytes shown as \\xNN"
# 9. A stop while the shells are closed (bins of d/10: about a minute of closing).
"$SBDEM_BIN" run "$scene" --out fine --set averaging.dr=0.00022 --set averaging.dz=0.00022 \
  --set averaging.start_degrees=0 > fine.log 2>&1 &
pid=$!
# The closing starts after the settled packing is written (prepared.h5) and the glue: wait for
# that file, not for a time (the settle takes 1-10 s, by the machine and its load).
for _ in $(seq 1200); do [[ -f fine/prepared.h5 ]] && break; kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
[[ -f fine/prepared.h5 ]] || fail "no fine/prepared.h5 within 120 s: $(tail -2 fine.log)"
sleep 1
kill -TERM "$pid"
for _ in $(seq 100); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
kill -0 "$pid" 2>/dev/null && { kill -9 "$pid"; fail "still running 10 s after SIGTERM while closing the shells"; }
wait "$pid"
expect 3 "stopped by SIGTERM while the averages' glued shells were closed" fine.log $?
json_resumable=$(/usr/bin/python3 -c "import json; print(json.load(open('fine/run.json'))['resumable'])")
[[ $json_resumable == True ]] || fail "run.json of the stop is not resumable"
echo "9. SIGTERM while closing the shells: exit 3, resumable"
echo "hostile_inputs: passed"
