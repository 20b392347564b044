#!/usr/bin/env bash
# Issue 18, item 7: a plane wall's velocity moves the plane. A sphere resting on a floor whose
# velocity is [0, 0, 0.01] m/s rides up with it: after 0.1 s the floor is at z = 1 mm and the
# sphere rests on it (it used to stay at z = a, the plane never moving, while the normal
# velocity pushed through the dashpot alone). A floor moving only in its own plane stays where
# it is (the tangential part is the belt velocity of the surface), and the energy balance
# books the moving wall's work in both; a restart continues the moving plane bit for bit.
# `sbdem keys` documents the key so.
set -uo pipefail
: "${SBDEM_BIN:?}"
fail() { echo "FAIL: $*" >&2; exit 1; }
scene() {  # velocity
  cat <<TOML
[scene]
kind = "particles"
[time]
duration = 0.1
[output]
snapshot_interval = 0.01
[[walls]]
kind = "plane"
point = [0, 0, 0]
normal = [0, 0, 1]
velocity = $1
[[particles.list]]
position = [0, 0, 0.001]
radius = 0.001
TOML
}
rm -rf up belt
scene "[0, 0, 0.01]" >up.toml
scene "[0.01, 0, 0]" >belt.toml
for s in up belt; do
  "$SBDEM_BIN" run $s.toml --out $s --quiet >$s.log 2>&1 || fail "$s: $(tail -2 $s.log)"
done
/usr/bin/python3 - <<'PY' || fail "the spheres are not where the walls put them"
import json
import h5py
for name, floor in (("up", 0.001), ("belt", 0.0)):
    x = h5py.File(name + "/particles.h5", "r")["particles/all/position/value"][-1][0]
    j = json.load(open(name + "/run.json"))
    rel = j["errors"]["energy_balance_relative_error"]
    print(f"{name}: final z = {x[2]:.7f} m (floor at {floor} m, radius 0.001 m), x = {x[0]:.2e} m, "
          f"energy balance {rel:.1e}")
    assert abs(x[2] - (floor + 0.001)) < 2e-5, (name, x)
    assert abs(rel) < 1e-2, (name, rel)
PY
# A moving plane's place is a function of the time only: a restart continues bit for bit.
command -v h5dump >/dev/null || fail "h5dump not found (Debian package hdf5-tools)"
attr() { h5dump -a "$2" "$1" | awk '/\(0\)/{print $2}'; }
steps=$(attr up/checkpoint.h5 /run/step)
rm -rf half
"$SBDEM_BIN" run up.toml --out half --quiet --set time.steps=$((steps / 2)) >half.log 2>&1 || fail "half: $(tail -2 half.log)"
"$SBDEM_BIN" run up.toml --restart half/checkpoint.h5 --quiet --set time.steps=$steps >>half.log 2>&1 ||
  fail "restart of half: $(tail -2 half.log)"
[[ "$(attr half/checkpoint.h5 /state_checksum)" == "$(attr up/checkpoint.h5 /state_checksum)" ]] ||
  fail "the moving plane's run restarted at step $((steps / 2)) does not end on the same state"
echo "restart at step $((steps / 2)) of $steps: the same final state (state_checksum)"
keys=$("$SBDEM_BIN" keys)
grep -q "velocity\` | 3 numbers | particles | m/s | \[0, 0, 0\] | Plane: its prescribed translation velocity. The normal part moves the plane (a piston" <<<"$keys" ||
  fail "sbdem keys does not document walls.velocity as a moving plane"
echo "moving_walls: ok"
