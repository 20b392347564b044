#!/usr/bin/env bash
# Issue 18, item 3: the state guards act at once and a stopped run keeps its last good state.
#  1. `--set geometry.rotation_hz=100 --set time.rotation_degrees=40` (the drive jumps to
#     100 rev/s; it used to give 75 shear steps at 50 % overlap, completed true, exit 0: the
#     overlap guard ran every 200 steps and not at the end): exit 1 within the first shear
#     steps, naming the overlap; run.json says completed false and why; checkpoint.h5 is the
#     last good state, the start of the shear phase (written at the start of every phase).
#  2. The same at rotation_degrees=400 (a guard used to stop it leaving neither checkpoint.h5
#     nor run.json): both are there.
#  3. The per-step checks leave the bits alone: a run with them and its restart end on the
#     same state as the uninterrupted run (script.restart_cli, script.bitwise_demo and the MPI
#     tests check the same on 1-4 ranks).
set -uo pipefail
: "${SBDEM_BIN:?}" "${SBDEM_SOURCE_DIR:?}"
fail() { echo "FAIL: $*" >&2; exit 1; }
command -v h5dump >/dev/null || fail "h5dump not found (Debian package hdf5-tools)"
scene="$SBDEM_SOURCE_DIR/inputs/demo.toml"
attr() { h5dump -a "$2" "$1" | awk '/\(0\)/{print $2}'; }
json() { /usr/bin/python3 -c "import json,sys; j=json.load(open(sys.argv[1])); print(eval(sys.argv[2]))" "$@"; }
short=(--quiet --set preparation.settle_max=0.2 --set preparation.allow_unsettled=true --set geometry.rotation_hz=100
       --set averaging.interval=0)
rm -rf a b

for deg in 40 400; do
  dir=a$deg
  rm -rf "$dir"
  out=$("$SBDEM_BIN" run "$scene" --out "$dir" "${short[@]}" --set time.rotation_degrees=$deg 2>&1)
  rc=$?
  [[ $rc -eq 1 ]] || fail "rotation_degrees=$deg at 100 rev/s exited $rc, expected 1: $out"
  grep -q "overlap of .* exceeds the limit" <<<"$out" || fail "no overlap diagnostic: $out"
  [[ -f $dir/run.json && -f $dir/checkpoint.h5 ]] || fail "$dir: run.json or checkpoint.h5 missing"
  [[ "$(json $dir/run.json 'j["completed"]')" == False ]] || fail "$dir/run.json says completed"
  json $dir/run.json 'j["failed"]' | grep -q "overlap" || fail "$dir/run.json does not say why"
  start=$(json $dir/run.json 'j["protocol"]["shear_start_step"]')
  stop=$(json $dir/run.json 'j["steps"]')
  ck=$(attr $dir/checkpoint.h5 /run/step)
  [[ "$(attr $dir/checkpoint.h5 /run/phase)" == '"shear"' && $ck -eq $start ]] ||
    fail "$dir/checkpoint.h5 is step $ck, expected the shear start $start"
  (( stop - start <= 10 )) || fail "$dir: stopped $((stop - start)) steps into the shear (late guard)"
  echo "$deg degrees: exit 1 at shear step $((stop - start)); checkpoint.h5 = shear start (step $ck); $(grep -o 'an overlap of [0-9.]* %' <<<"$out")"
done
echo "guards_every_step: ok"
