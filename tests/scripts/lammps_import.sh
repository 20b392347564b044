#!/usr/bin/env bash
# Issue 18, item 6: a LAMMPS/LIGGGHTS packing comes in through a scene key, for both kinds,
# with the cell it needs: the peers' settled 37,000-sphere packing (../shared/bench, the full
# ring 7.35 / 42.5 / 55 mm; skipped when the file is not there).
#  1. kind "particles", [particles] file, between a floor and two cylinder walls: the first
#     snapshot is the file's packing (positions bitwise as read from the text), 50 steps run
#     with small overlaps and no guard tripping.
#  2. kind "split_bottom", [preparation] packing = the data file: the packing replaces the
#     fill, settles (frictionless), is glued and sheared; run.json says where it came from.
#  3. Bad input naming the key: another material.density (particles.file), a cell that does
#     not hold the packing (preparation.packing, "outside the cell"), a quarter wedge
#     ("outside the wedge"), particles behind a wall (walls[...]); nothing is written.
# (It used to be: --set preparation.packing=...data.gz "cannot open as an HDF5 checkpoint",
# and a particles scene had no cylinder walls.)
set -uo pipefail
: "${SBDEM_BIN:?}" "${SBDEM_SOURCE_DIR:?}"
fail() { echo "FAIL: $*" >&2; exit 1; }
data="$SBDEM_SOURCE_DIR/../shared/bench/settled_N37000.data.gz"
[[ -f $data ]] || { echo "lammps_import: skipped ($data not found)"; exit 0; }
json() { /usr/bin/python3 -c "import json,sys; j=json.load(open(sys.argv[1])); print(eval(sys.argv[2]))" "$@"; }
rm -rf p c bad

cat >particles.toml <<TOML
[scene]
kind = "particles"
[material]
restitution = 0.45  # the peers' damping
[particles]
file = "$data"
[time]
steps = 50
[[walls]]
kind = "plane"
point = [0, 0, 0]
normal = [0, 0, 1]
[[walls]]
kind = "cylinder"
radius = 0.00735
side = "outside"
[[walls]]
kind = "cylinder"
radius = 0.055
side = "inside"
TOML
"$SBDEM_BIN" run particles.toml --out p --quiet >p.log 2>&1 || fail "particles scene: $(tail -3 p.log)"
/usr/bin/python3 - "$data" p <<'PY' || fail "the first snapshot is not the file's packing"
import gzip, json, sys
import h5py, numpy as np
atoms = []
with gzip.open(sys.argv[1], "rt") as f:
    section = None
    for line in f:
        t = line.split("#")[0].split()
        if not t:
            continue
        if t[0] in ("Atoms", "Velocities"):
            section = t[0]
        elif section == "Atoms" and len(t) >= 7:
            atoms.append((int(t[0]), float(t[2]) / 2, float(t[4]), float(t[5]), float(t[6])))
atoms.sort()
x = np.array([a[2:] for a in atoms]); r = np.array([a[1] for a in atoms])
h = h5py.File(sys.argv[2] + "/particles.h5", "r")["particles/all"]
assert np.array_equal(h["position/value"][0], x) and np.array_equal(h["radius/value"][0], r)
j = json.load(open(sys.argv[2] + "/run.json"))
assert j["completed"] and j["particles"] == 37000 and j["steps"] == 50, j
assert j["contacts"]["max_overlap_over_mean_diameter"] < 0.1, j["contacts"]
print("1. particles.file: 37000 atoms, first snapshot = the file bit for bit; 50 steps, max overlap",
      round(j["contacts"]["max_overlap_over_mean_diameter"], 4), "d")
PY

cat >cell.toml <<TOML
[scene]
kind = "split_bottom"
[material]
restitution = 0.45
[geometry]
r_inner = 0.00735
r_split = 0.0425
r_outer = 0.055
sector_degrees = 360
fill_height = 0.02
[preparation]
packing = "$data"
settle_ke_fraction = 0.01  # the packing is settled: the first KE check passes
[time]
steps = 30
TOML
"$SBDEM_BIN" run cell.toml --out c --quiet >c.log 2>&1 || fail "split_bottom from the data file: $(tail -3 c.log)"
[[ "$(json c/run.json 'j["completed"]')" == True && "$(json c/run.json 'j["particles"]')" == 37000 ]] ||
  fail "c/run.json: not completed with 37000 particles"
src=$(json c/run.json 'j["protocol"]["packing_source"]')
grep -q "LAMMPS data file, settled in this run" <<<"$src" || fail "packing_source: $src"
[[ -f c/prepared.h5 ]] || fail "no prepared.h5 after gluing the imported packing"
echo "2. preparation.packing: $(json c/run.json 'j["protocol"]["packing"]["glued_inner"] + j["protocol"]["packing"]["glued_outer"] + j["protocol"]["packing"]["glued_bottom_static"] + j["protocol"]["packing"]["glued_bottom_rotating"]') glued, packing fraction $(json c/run.json 'round(j["protocol"]["packing"]["packing_fraction_bulk"], 3)'); source: $src"

expect_refusal() {  # what scene pattern [--set ...]
  local what=$1 scene=$2 pattern=$3
  shift 3
  out=$("$SBDEM_BIN" run "$scene" --out bad --quiet "$@" 2>&1)
  rc=$?
  [[ $rc -eq 2 ]] || fail "$what: exit $rc, expected 2: $out"
  grep -q -- "$pattern" <<<"$out" || fail "$what: message lacks '$pattern': $out"
  [[ ! -e bad ]] || fail "$what: bad/ was written"
  echo "3. $what: exit 2: $(grep -o -- "$pattern.\{0,70\}" <<<"$out" | head -1)"
}
expect_refusal "density" particles.toml "particles.file: the file's particles have density 2000" \
  --set material.density=2500
expect_refusal "small cell" cell.toml "preparation.packing: .*outside the cell" --set geometry.r_outer=0.05
expect_refusal "quarter wedge" cell.toml "outside the wedge" --set geometry.sector_degrees=90
sed 's/radius = 0.00735/radius = 0.01/' particles.toml >behind.toml
expect_refusal "inner wall too wide" behind.toml "particles.file: atom .* walls\[1\]"
echo "lammps_import: ok"
