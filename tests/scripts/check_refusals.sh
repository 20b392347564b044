#!/usr/bin/env bash
# Issue 18, item 8: meaningless settings no longer pass `check` and run to exit 0. Each case
# must exit 2 from both `check` and `run`, name the key and write nothing:
#   averaging.start_degrees beyond the run (fields.h5 with 0 samples), rotation_hz = 0 (0 shear
#   steps), snapshot_interval = 1e-9 (a snapshot every step), an initial velocity of 1e300
#   (KE overflowed to null), seed 2^64 - 1 (silently clamped to 2^63 - 1), --out '' (wrote to
#   ./out/SCENE; run only), radius_ratio = 100 (refused as "smallest pair overdamped" without
#   naming radius_ratio).
set -uo pipefail
: "${SBDEM_BIN:?}" "${SBDEM_SOURCE_DIR:?}"
fail() { echo "FAIL: $*" >&2; exit 1; }
demo="$SBDEM_SOURCE_DIR/inputs/demo.toml"
rm -rf out x && mkdir -p empty
cat >fast.toml <<'TOML'
[scene]
kind = "particles"
[time]
duration = 0.01
[[particles.list]]
position = [0, 0, 0]
velocity = [1e300, 0, 0]
radius = 0.001
TOML
printf '[scene]\nkind = "split_bottom"\nseed = 18446744073709551615\n' >seed.toml

case_() {  # name pattern command... ("run" cases get --out x appended unless given)
  local name=$1 pattern=$2
  shift 2
  out=$("$@" 2>&1)
  rc=$?
  [[ $rc -eq 2 ]] || fail "$name: exit $rc, expected 2: $out"
  grep -q -- "$pattern" <<<"$out" || fail "$name: the message does not name '$pattern': $out"
  [[ ! -e x && ! -e out ]] || fail "$name: wrote x/ or out/"
  printf '  %-22s exit 2: %s\n' "$name" "$(grep -o -- "$pattern.\{0,70\}" <<<"$out" | head -1)"
}
for cmd in check run; do
  extra=()
  [[ $cmd == run ]] && extra=(--out x)
  case_ "$cmd start_degrees" "averaging.start_degrees" "$SBDEM_BIN" $cmd "$demo" "${extra[@]}" --set averaging.start_degrees=50
  case_ "$cmd rotation_hz=0" "geometry.rotation_hz" "$SBDEM_BIN" $cmd "$demo" "${extra[@]}" --set geometry.rotation_hz=0
  case_ "$cmd snapshot 1e-9" "output.snapshot_interval" "$SBDEM_BIN" $cmd "$demo" "${extra[@]}" --set output.snapshot_interval=1e-9
  case_ "$cmd velocity 1e300" "particles.list\[0\].velocity" "$SBDEM_BIN" $cmd fast.toml "${extra[@]}"
  case_ "$cmd seed 2^64-1" "scene.seed: out of range" "$SBDEM_BIN" $cmd seed.toml "${extra[@]}"
  case_ "$cmd radius_ratio 100" "particles.radius_ratio" "$SBDEM_BIN" $cmd "$demo" "${extra[@]}" --set particles.radius_ratio=100
done
case_ "run --out ''" "--out: an empty directory name" "$SBDEM_BIN" run "$demo" --out ''
echo "check_refusals: ok"
