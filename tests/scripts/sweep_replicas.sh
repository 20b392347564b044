#!/usr/bin/env bash
# Replicas as a sweep feature, end to end on real tiny runs (issue 26 item 4, issue 31):
#   1. a [[point]] with replicas = 3 runs as g10_r1..g10_r3, scene.seed 3, 4, 5 (the cell's seed
#      + i - 1), each from its own prepared packing (run.json's scene_as_run and
#      protocol.packing_source say so)
#   2. tools/rheology.py combines them into one ensemble g10 of 3 replicas (fits.json)
#   3. a copy of one replica's directory beside them is refused (exit 2), naming both directories
# Needs SBDEM_BIN (sbdem) and SBDEM_MPIRUN (tools/mpirun), as ctest sets them.
set -uo pipefail
: "${SBDEM_BIN:?SBDEM_BIN must point at the sbdem executable}"
: "${SBDEM_MPIRUN:?SBDEM_MPIRUN must point at tools/mpirun}"
src="${SBDEM_SOURCE_DIR:-$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)}"
sweep="$src/tools/sweep"
py=/usr/bin/python3
export SBDEM_BIN SBDEM_MPIRUN MPLBACKEND=Agg

fail() { echo "FAIL: $*" >&2; exit 1; }
work="$PWD/sweep_replicas"
rm -rf "$work"
mkdir -p "$work"
cd "$work" || exit 1

cat >rep.toml <<EOF
[sweep]
name = "rep"
base = "$src/tests/data/sweep_tiny_cell.toml"
out = "out"
ranks = 1
jobs = 1
[set]
"time.steps" = 2000
[[point]]
"gravity.g" = 10.0
replicas = 3
EOF

# 1. the replicas run, each its own packing
"$sweep" rep.toml --run >run.log 2>&1
rc=$?
cat run.log
[[ $rc -eq 0 ]] || fail "the sweep of replicas exited $rc"
"$py" - out <<'PY' || fail "the replicas are not independent fills"
import json, sys, tomllib
seeds, packings = [], []
for i in (1, 2, 3):
    j = json.load(open(f"{sys.argv[1]}/g10_r{i}/run.json"))
    assert j.get("completed"), f"g10_r{i} not complete"
    seeds.append(tomllib.loads(j["scene_as_run"])["scene"]["seed"])
    packings.append(j["protocol"]["packing_source"])
    p = json.load(open(f"{sys.argv[1]}/g10_r{i}/point.json"))
    assert (p["replica"], p["replicas"], p["replica_group"]) == (i, 3, "g10"), p
print("seeds", seeds, "packings", packings)
assert seeds == [3, 4, 5], seeds
assert len(set(packings)) == 3 and all("prepared.h5" in s for s in packings), packings
PY

# 2. one ensemble of the three
"$py" "$src/tools/rheology.py" out --out report >rheo.log 2>&1
rc=$?
cat rheo.log
[[ $rc -le 1 ]] || fail "rheology.py exited $rc on independent replicas"
if ls out/*/fields.h5 >/dev/null 2>&1; then
  "$py" -c "
import json
r = json.load(open('report/fits.json'))['runs']
assert r['g10']['replicas'] == 3 and r['g10']['members'] == ['g10_r1', 'g10_r2', 'g10_r3'], r.get('g10')
assert all(r[f'g10_r{i}']['replica_of'] == 'g10' for i in (1, 2, 3))
" || fail "rheology.py did not combine the replicas into one ensemble"

  # 3. a copy is no replica
  cp -r out/g10_r2 out/g10_r2_copy
  "$py" "$src/tools/rheology.py" out --out report2 >dup.log 2>&1
  rc=$?
  cat dup.log
  [[ $rc -eq 2 ]] || fail "a copied replica was not refused (exit $rc, expected 2)"
  grep -q "copies of one run" dup.log || fail "the refusal does not say the runs are copies"
  { grep -q "out/g10_r2, " dup.log && grep -q "out/g10_r2_copy" dup.log; } || fail "the refusal does not name both directories"
else
  echo "SKIP: no fields.h5 in the tiny runs: parts 2 and 3 need them"
fi
echo "sweep_replicas: ok"
