#!/usr/bin/env bash
# [parallel] decomposition = "auto", the default (issue 17): a particles scene of a box on the
# axis (inputs/verify_bed.toml), where sectors cannot be cut, runs on 2 ranks by default with
# METIS, says so, and records it in run.json, with the same final state as on 1 rank (bit for
# bit); a split-bottom cell (tests/data/sweep_tiny_cell.toml) gets sectors; asking for sectors
# on the bed is still refused, naming parallel.decomposition (exit 2).
set -uo pipefail
: "${SBDEM_BIN:?}" "${SBDEM_MPIRUN:?}" "${SBDEM_SOURCE_DIR:?}"
py=/usr/bin/python3
fail() { echo "FAIL: $*" >&2; exit 1; }
work="$PWD/decomposition_auto"
rm -rf "$work"
mkdir -p "$work"
cd "$work" || exit 1
bed="$SBDEM_SOURCE_DIR/inputs/verify_bed.toml"
short=(--set time.steps=3000)

"$SBDEM_MPIRUN" -np 2 "$SBDEM_BIN" run "$bed" --out bed2 "${short[@]}" >bed2.log 2>&1 ||
  { cat bed2.log; fail "the bed did not run on 2 ranks by default"; }
grep -q "decomposition metis on 2 ranks (auto" bed2.log || { cat bed2.log; fail "the choice was not printed"; }
"$SBDEM_BIN" run "$bed" --out bed1 "${short[@]}" --quiet || fail "the bed on 1 rank"
"$SBDEM_MPIRUN" -np 2 "$SBDEM_BIN" run "$SBDEM_SOURCE_DIR/tests/data/sweep_tiny_cell.toml" --out cell \
  --set time.steps=200 >cell.log 2>&1 || { cat cell.log; fail "the cell on 2 ranks"; }
grep -q "decomposition sectors on 2 ranks (auto" cell.log || { cat cell.log; fail "the cell did not get sectors"; }
"$py" - <<'PY' || fail "run.json decomposition / same bits"
import json, h5py
d2, d1, c = (json.load(open(f"{n}/run.json"))["decomposition"] for n in ("bed2", "bed1", "cell"))
assert d2 == {"requested": "auto", "used": "metis", "ranks": 2}, d2
assert d1 == {"requested": "auto", "used": "sectors", "ranks": 1}, d1
assert c["used"] == "sectors", c
with h5py.File("bed1/checkpoint.h5") as a, h5py.File("bed2/checkpoint.h5") as b:
    for k in ("position", "velocity", "angular_velocity"):
        assert a["particles"][k][()].tobytes() == b["particles"][k][()].tobytes(), k
print("run.json: bed auto -> metis on 2 ranks (sectors on 1), same final state bit for bit; cell auto -> sectors")
PY
out=$("$SBDEM_MPIRUN" -np 2 "$SBDEM_BIN" run "$bed" --out refused "${short[@]}" --set 'parallel.decomposition="sectors"' 2>&1)
code=$?
[[ $code -eq 2 ]] && grep -q "parallel.decomposition" <<<"$out" || fail "sectors on 2 ranks not refused (exit $code): $out"
[[ ! -e refused/run.json ]] || fail "the refused run wrote run.json"
echo "decomposition_auto: ok"
