#!/usr/bin/env bash
# Issue 18, item 2: a bed that did not settle is not sheared without a word.
#  1. `--set gravity.g=1.0 --set preparation.settle_max=0.1` (the bed is still falling when
#     settle_max ends; it used to be glued and sheared, exit 0): exit 1 with a message naming
#     preparation.settle_max and the energies; run.json (completed false, "failed", the last
#     good checkpoint) and a readable checkpoint.h5 are left; no prepared.h5.
#  2. The same with preparation.allow_unsettled = true shears it (exit 0), and run.json says
#     "settled": false and packing_source "not settled" (never "settled in this run").
#  3. g = 0 has a settling criterion too (E = m (d/t_c)^2 instead of m g d, which is 0): the
#     fill at rest settles and the run ends (exit 0, "settled": true); check warns that nothing
#     packs the fill.
set -uo pipefail
: "${SBDEM_BIN:?}" "${SBDEM_SOURCE_DIR:?}"
fail() { echo "FAIL: $*" >&2; exit 1; }
command -v h5dump >/dev/null || fail "h5dump not found (Debian package hdf5-tools)"
scene="$SBDEM_SOURCE_DIR/inputs/demo.toml"
rm -rf a b c
json() { /usr/bin/python3 -c "import json,sys; j=json.load(open(sys.argv[1])); print(eval(sys.argv[2]))" "$@"; }

out=$("$SBDEM_BIN" run "$scene" --out a --quiet --set gravity.g=1.0 --set preparation.settle_max=0.1 2>&1)
rc=$?
[[ $rc -eq 1 ]] || fail "an unsettled bed exited $rc, expected 1: $out"
grep -q "did not settle within preparation.settle_max = 0.1 s" <<<"$out" || fail "no settling message: $out"
grep -q "allow_unsettled" <<<"$out" || fail "the message does not say how to shear it anyway: $out"
[[ "$(json a/run.json 'j["completed"]')" == False ]] || fail "run.json says completed"
json a/run.json 'j["failed"]' | grep -q "did not settle" || fail "run.json does not say why it failed"
[[ "$(json a/run.json 'j["last_good_checkpoint"]["phase"]')" == settle ]] || fail "no last good checkpoint in run.json"
[[ "$(json a/run.json 'j["protocol"]["settle"]["settled"]')" == False ]] || fail "protocol.settle.settled is not false"
json a/run.json 'j["protocol"]["packing_source"]' | grep -q "not settled" || fail "packing_source claims a settled bed"
h5dump -a /run/step a/checkpoint.h5 >/dev/null || fail "a/checkpoint.h5 does not read"
[[ ! -e a/prepared.h5 ]] || fail "an unsettled bed was glued (a/prepared.h5)"
echo "1. $(grep -o 'settle: the bed did not settle.\{0,120\}' <<<"$out")..."

"$SBDEM_BIN" run "$scene" --out b --quiet --set gravity.g=1.0 --set preparation.settle_max=0.1 \
  --set preparation.allow_unsettled=true --set time.steps=20 >b.log 2>&1 || fail "allow_unsettled: $(tail -2 b.log)"
[[ "$(json b/run.json 'j["protocol"]["settle"]["settled"]')" == False ]] || fail "b: settled is not false"
src=$(json b/run.json 'j["protocol"]["packing_source"]')
grep -q "not settled" <<<"$src" || fail "b: packing_source is '$src'"
grep -q "shearing it anyway" b.log || fail "b: no warning that the bed is sheared unsettled"
echo "2. allow_unsettled: exit 0, packing_source: $src"

cat >cell0.toml <<'TOML'
[scene]
kind = "split_bottom"
[geometry]
r_inner = 0.010
r_split = 0.030
r_outer = 0.040
fill_height = 0.006
[gravity]
g = 0
[time]
steps = 20
TOML
out=$("$SBDEM_BIN" check cell0.toml 2>&1) || fail "check of a g = 0 cell: $out"
grep -q "gravity.g: 0: nothing packs the fill" <<<"$out" || fail "no g = 0 warning: $out"
"$SBDEM_BIN" run cell0.toml --out c --quiet >c.log 2>&1 || fail "g = 0 did not settle: $(tail -2 c.log)"
[[ "$(json c/run.json 'j["protocol"]["settle"]["settled"]')" == True ]] || fail "g = 0: not settled"
echo "3. g = 0: settled after $(json c/run.json 'j["protocol"]["settle"]["steps"]') steps, threshold $(json c/run.json 'j["protocol"]["settle"]["threshold_J"]') J"
echo "settle_criterion: ok"
