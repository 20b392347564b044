#!/usr/bin/env bash
# Issue 18, item 5: the restart hint continues the run that was stopped.
#  1. A run with --set overrides (time.rotation_degrees=1 among them) stopped by its wall
#     limit prints "Continue with: sbdem run SCENE --set ... --restart DIR/checkpoint.h5";
#     that command, run as printed (again and again while it stops at the wall limit), ends
#     the run at the overridden length: the shear start plus the steps `sbdem info` gives for
#     the same overrides (the hint used to drop them: the restart ran to the file's 40 degrees).
#  2. The checkpoint carries the scene as run: /run/scene has every key, the overrides
#     applied (rotation_degrees = 1.0) and listed.
#  3. A restart with another averaging grid (averaging.dr) is bad input: exit 2 naming
#     averaging.dr (it used to fail at run time, exit 1); nothing is written.
set -uo pipefail
: "${SBDEM_BIN:?}" "${SBDEM_SOURCE_DIR:?}"
fail() { echo "FAIL: $*" >&2; exit 1; }
command -v h5dump >/dev/null || fail "h5dump not found (Debian package hdf5-tools)"
scene="$SBDEM_SOURCE_DIR/inputs/demo.toml"
json() { /usr/bin/python3 -c "import json,sys; j=json.load(open(sys.argv[1])); print(eval(sys.argv[2]))" "$@"; }
sets=(--set time.rotation_degrees=1 --set averaging.start_degrees=0.5 --set preparation.settle_max=0.03
      --set preparation.allow_unsettled=true --set output.snapshot_interval=0 --set output.wall_limit=0.3)
rm -rf out

# A part that stops at the wall limit exits 3 (stopped cleanly, resumable); 0 ends the run.
ok_or_stopped() { local rc=$?; [[ $rc -eq 0 || $rc -eq 3 ]]; }
out=$("$SBDEM_BIN" run "$scene" --out out "${sets[@]}" --quiet 2>&1); ok_or_stopped || fail "first part: $out"
parts=1
while grep -q "Continue with: " <<<"$out"; do
  hint=$(grep -o "Continue with: .*" <<<"$out" | sed 's/^Continue with: sbdem //')
  [[ $parts -eq 1 ]] && echo "1. hint: sbdem $hint"
  grep -q -- "--set time.rotation_degrees=1" <<<"$hint" || fail "the hint drops the overrides: $hint"
  out=$(eval "\"$SBDEM_BIN\" $hint --quiet" 2>&1); ok_or_stopped || fail "part $((parts + 1)) ($hint): $out"
  parts=$((parts + 1))
  (( parts < 40 )) || fail "still not done after $parts parts"
done
[[ "$(json out/run.json 'j["completed"]')" == True ]] || fail "the continued run did not complete"
want=$("$SBDEM_BIN" info "$scene" "${sets[@]}" 2>/dev/null | awk '/^run /{print $2}')
start=$(json out/run.json 'j["protocol"]["shear_start_step"]')
got=$(json out/run.json 'j["steps"]')
[[ $got -eq $((start + want)) ]] || fail "the run ended at step $got, expected $start + $want (1 degree)"
echo "   $parts parts, ended at step $got = shear start $start + $want steps of 1 degree"

text=$(h5dump -d /run/scene out/checkpoint.h5)
for k in "rotation_degrees = 1.0" "--set time.rotation_degrees=1" "dt_fraction = 50.0" "density = 2000.0" \
         "allow_unsettled = true" "decomposition = "; do
  grep -qF -- "$k" <<<"$text" || fail "/run/scene lacks '$k'"
done
echo "2. checkpoint.h5 /run/scene: the scene as run, every key (rotation_degrees = 1.0, overrides listed)"

before=$(md5sum out/checkpoint.h5 out/run.json)
out=$("$SBDEM_BIN" run "$scene" "${sets[@]}" --set time.rotation_degrees=3 --set averaging.dr=0.005 \
      --restart out/checkpoint.h5 --quiet 2>&1)
rc=$?
[[ $rc -eq 2 ]] || fail "a restart with another averaging.dr exited $rc, expected 2: $out"
grep -q "averaging.dr is 0.005" <<<"$out" || fail "the refusal does not name averaging.dr: $out"
[[ "$(md5sum out/checkpoint.h5 out/run.json)" == "$before" ]] || fail "the refused restart changed out/"
echo "3. $(grep -o 'averaging.dr is .\{0,100\}' <<<"$out")..."
echo "restart_scene_as_run: ok"
