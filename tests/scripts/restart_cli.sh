#!/usr/bin/env bash
# sbdem run --restart continues a run bit for bit through the command line: "run to the end"
# against "run to step n (--set time.steps), then --restart checkpoint.h5 to the end", on
# 1 -> 2 ranks (restarting in the first run's directory, the default) and 2 -> 3 ranks (into
# another --out). The final checkpoints must have the same /@state_checksum, a hash of the
# bytes of every particle state field, every spring, the clock and the drive; h5diff then
# also reports no difference in /particles and /springs. The continued run appends its
# snapshots to particles.h5 (one series: every snapshot of the reference at the same steps,
# bit for bit, and one at the restart step), and rewrites run.json, which names the checkpoint.
# The run's energy balance continues through the checkpoint: the continued run.json reports
# the same wall work, dissipation and residual as the uninterrupted one (to round-off: the
# ledger is a sum over ranks, reordered when the rank count changes).
set -uo pipefail
: "${SBDEM_BIN:?}" "${SBDEM_MPIRUN:?}"
fail() { echo "FAIL: $*" >&2; exit 1; }
command -v h5dump >/dev/null || fail "h5dump not found (Debian package hdf5-tools)"

attr() { h5dump -a "$2" "$1" | awk '/\(0\)/{print $2}'; }  # attr FILE /path@name-as-path
same_state() {  # same_state REF OTHER
  local a b
  a=$(attr "$1" /state_checksum) b=$(attr "$2" /state_checksum)
  [[ -n "$a" && "$a" == "$b" ]] || {
    h5diff -r "$1" "$2" /particles /particles | grep -v "^0 differences" | head -20 >&2
    fail "$2: state differs from $1 (state_checksum $b vs $a)"
  }
  h5diff -q "$1" "$2" /particles /particles || fail "h5diff: /particles differ ($2)"
  h5diff -q "$1" "$2" /springs /springs || fail "h5diff: /springs differ ($2)"
}

same_balance() {  # same_balance REF_RUN_JSON OTHER_RUN_JSON
  /usr/bin/python3 - "$1" "$2" <<'PY' || fail "$2: energy balance differs from $1"
import json, sys
a, b = (json.load(open(f))["energy"]["balance"] for f in sys.argv[1:3])
for k in ("work_walls_J", "dissipated_damping_J", "dissipated_sliding_J", "now_total_J", "start_total_J"):
    scale = max(abs(a[k]), 1e-300)
    if abs(a[k] - b[k]) > 1e-9 * scale:
        sys.exit(f"{k}: {b[k]!r} vs {a[k]!r}")
if not abs(a["relative_error"]) < 1e-2 or a["dissipated_damping_J"] <= 0:
    sys.exit(f"implausible balance: {a}")
PY
}

rm -rf ref b c c3 d s s2 sref && cat > cell.toml <<'TOML'
[scene]
kind = "split_bottom"
seed = 7
[geometry]
r_inner = 0.010
r_split = 0.030
r_outer = 0.040
sector_degrees = 90.0
rotation_hz = 0.1
fill_height = 0.012
[preparation]
settle_max = 0.02
allow_unsettled = true  # plumbing: the short settle cannot converge
[time]
steps = 400
[output]
snapshot_interval = 0.002
TOML

"$SBDEM_BIN" run cell.toml --out ref --quiet || fail "reference run failed"

# 1 -> 2 ranks, continuing in the first run's directory.
"$SBDEM_BIN" run cell.toml --out b --quiet --set time.steps=150 || fail "first part (b) failed"
step=$(attr b/checkpoint.h5 /run/step)
"$SBDEM_MPIRUN" -np 2 "$SBDEM_BIN" run cell.toml --restart b/checkpoint.h5 --quiet ||
  fail "restart of b on 2 ranks failed"
same_state ref/checkpoint.h5 b/checkpoint.h5
same_balance ref/run.json b/run.json
[[ ! -e b/particles_restart_$step.h5 ]] || fail "b/particles_restart_$step.h5 written: particles.h5 not continued"
/usr/bin/python3 - ref/particles.h5 b/particles.h5 "$step" <<'PY' || fail "b/particles.h5 is not one series equal to the reference's"
import sys, h5py, numpy as np
a, b, restart = h5py.File(sys.argv[1], "r")["particles/all"], h5py.File(sys.argv[2], "r")["particles/all"], int(sys.argv[3])
sa, sb = list(a["position/step"][()]), list(b["position/step"][()])
assert sb == sorted(set(sb)), "steps not increasing"
assert sorted(set(sb) - set(sa)) in ([], [restart]), (set(sb) - set(sa), restart)
assert set(sa) <= set(sb), set(sa) - set(sb)
for i, s in enumerate(sa):
    j = sb.index(s)
    for k in ("position", "velocity", "angular_velocity", "species"):
        assert a[k + "/value"][i].tobytes() == b[k + "/value"][j].tobytes(), (k, s)
for k in ("radius", "id"):
    assert a[k + "/value"][()].tobytes() == b[k + "/value"][()].tobytes(), k
print(f"b/particles.h5: one series of {len(sb)} snapshots, the reference's {len(sa)} bit for bit")
PY
grep -q "particles.h5:/xdmf/position_0<" b/particles.xdmf || fail "b/particles.xdmf does not list the series"
grep -q '"restarted_from"' b/run.json || fail "b/run.json was not rewritten by the restart"
grep -q '"ranks": 2' b/run.json || fail "b/run.json does not report the restart's 2 ranks"
[[ "$(grep -m1 '"steps"' b/run.json)" == "$(grep -m1 '"steps"' ref/run.json)" ]] ||
  fail "the continued run did not end at the reference's final step"
[[ ! -e b/checkpoint.h5.tmp ]] || fail "b/checkpoint.h5.tmp left behind"

# 2 -> 3 ranks, into another output directory; the first run's directory is left as it was.
"$SBDEM_MPIRUN" -np 2 "$SBDEM_BIN" run cell.toml --out c --quiet --set time.steps=90 ||
  fail "first part (c) failed"
sum_before=$(md5sum c/checkpoint.h5 c/run.json)
"$SBDEM_MPIRUN" -np 3 "$SBDEM_BIN" run cell.toml --restart c/checkpoint.h5 --out c3 --quiet ||
  fail "restart of c on 3 ranks failed"
same_state ref/checkpoint.h5 c3/checkpoint.h5
same_balance ref/run.json c3/run.json
[[ "$(md5sum c/checkpoint.h5 c/run.json)" == "$sum_before" ]] || fail "the restart changed c/"

# Inside a spin-up of the drive (time.spinup_degrees: the whole run is in it here): 1 -> 2 ranks.
spin=(--set time.spinup_degrees=0.5)
"$SBDEM_BIN" run cell.toml --out sref --quiet "${spin[@]}" || fail "spin-up reference run failed"
"$SBDEM_BIN" run cell.toml --out s --quiet "${spin[@]}" --set time.steps=150 || fail "first part (s) failed"
"$SBDEM_MPIRUN" -np 2 "$SBDEM_BIN" run cell.toml --restart s/checkpoint.h5 --quiet "${spin[@]}" ||
  fail "restart of s (inside the spin-up) failed"
same_state sref/checkpoint.h5 s/checkpoint.h5
[[ "$(attr sref/checkpoint.h5 /state_checksum)" != "$(attr ref/checkpoint.h5 /state_checksum)" ]] ||
  fail "the spin-up changed nothing"
out=$("$SBDEM_BIN" run cell.toml --restart s/checkpoint.h5 --out s2 2>&1)
[[ $? -eq 2 ]] && grep -q "time.spinup_degrees" <<<"$out" || fail "a restart without the spin-up was not refused: $out"

# A scene that is not the checkpoint's run is refused (exit 2, nothing written).
out=$("$SBDEM_BIN" run cell.toml --restart ref/checkpoint.h5 --out d --set material.friction=0.5 2>&1)
rc=$?
[[ $rc -eq 2 ]] || fail "restart with other physics exited $rc, expected 2: $out"
grep -q "material.friction" <<<"$out" || fail "the refusal does not name material.friction: $out"
[[ ! -e d ]] || fail "a refused restart wrote d/"
echo "restart_cli: ok (1->2 and 2->3 ranks bitwise equal to the uninterrupted run)"
