#!/usr/bin/env bash
# Issue 29: the observables series (observables.h5, /observables in H5MD style).
#  1. Layout: every observable a group with value (unit attribute), step, time, extendible and
#     chunked; rows at every output.observables_interval on the global step grid.
#  2. The series of a 1-rank run and of a 2-rank run are the same bits (energies, contacts,
#     overlap, torques: exact sums over the ranks), the energy balance to 1e-9 relative.
#  3. A 2-rank run stopped by the test hook after the last checkpoint (so its file holds rows
#     past the checkpoint, as a crash would leave them) and continued with --restart gives the
#     uninterrupted run's series: each step once, the same bits (energy balance to 1e-9).
#  4. Torques: on the settled bed at rest (end of settling, no friction, walls still) both are
#     tiny; under shear the particles hold the rotating part back (torque < 0) and drag the
#     static part along (> 0), and over the last part of the shear their sum is small against
#     either (the bed's angular momentum about the axis is steady).
#  5. A negative output.observables_interval is refused naming the key (exit 2).
set -uo pipefail
: "${SBDEM_BIN:?}" "${SBDEM_MPIRUN:?}"
fail() { echo "FAIL: $*" >&2; exit 1; }
py=/usr/bin/python3
rm -rf one p1 p2 cut cut_first.h5 bad && cat > cell.toml <<'TOML'
[scene]
kind = "split_bottom"
seed = 7
[geometry]
r_inner = 0.010
r_split = 0.030
r_outer = 0.040
sector_degrees = 90.0
rotation_hz = 1.0
fill_height = 0.012
[preparation]
settle_max = 0.3
allow_unsettled = true
[time]
steps = 15000
[output]
observables_interval = 0.002
checkpoint_interval = 0.01
TOML
SECONDS=0
# The bed, settled once and sheared for about 80 degrees on 1 rank (parts 1 and 4).
"$SBDEM_BIN" run cell.toml --out one --quiet 2>one.err || { cat one.err; fail "the 1-rank run failed"; }
echo "run one: $SECONDS s"
# From its prepared packing, a short shear on 1 and 2 ranks, and the cut one (parts 2 and 3).
short=(--quiet --set preparation.packing=one/prepared.h5 --set time.steps=1200 --set output.observables_interval=0.0003)
"$SBDEM_BIN" run cell.toml --out p1 "${short[@]}" 2>p1.err || { cat p1.err; fail "the 1-rank short run failed"; }
"$SBDEM_MPIRUN" -np 2 "$SBDEM_BIN" run cell.toml --out p2 "${short[@]}" 2>p2.err || { cat p2.err; fail "the 2-rank short run failed"; }
# The cut run: a first part to step 500 of the shear, its final checkpoint kept aside; the run
# continued to the end (rows and checkpoints past it); then, as after a crash that lost every
# later checkpoint, continued again from the one kept aside: its rows past that step must go.
"$SBDEM_MPIRUN" -np 2 "$SBDEM_BIN" run cell.toml --out cut "${short[@]}" --set time.steps=500 2>cut.err ||
  { cat cut.err; fail "the first part of the cut run failed"; }
cp cut/checkpoint.h5 cut_first.h5
"$SBDEM_MPIRUN" -np 2 "$SBDEM_BIN" run cell.toml --restart cut/checkpoint.h5 "${short[@]}" 2>>cut.err ||
  { cat cut.err; fail "the continued cut run failed"; }
cp cut_first.h5 cut/checkpoint.h5
"$SBDEM_MPIRUN" -np 2 "$SBDEM_BIN" run cell.toml --restart cut/checkpoint.h5 "${short[@]}" 2>>cut.err ||
  { cat cut.err; fail "the second continuation of the cut run failed"; }
echo "runs: $SECONDS s"

"$py" - <<'PY' || fail "the observables series are wrong (see above)"
import h5py, json, numpy as np
EXACT = ["kinetic_energy_translational", "kinetic_energy_rotational", "elastic_energy",
         "potential_energy_gravity", "contacts", "max_overlap_over_mean_diameter",
         "torque_rotating_part", "torque_static_part"]
ROUNDOFF = ["energy_balance_residual", "energy_balance_relative_error"]

def series(run):
    with h5py.File(run + "/observables.h5", "r") as f:
        assert f["h5md"].attrs["version"].tolist() == [1, 1], "no H5MD version"
        out = {}
        for name, g in f["observables"].items():
            v, s, t = g["value"], g["step"], g["time"]
            assert v.maxshape == (None,) and v.chunks, f"{run}: {name}/value not extendible and chunked"
            assert len(v) == len(s) == len(t), f"{run}: {name}: value, step, time of other lengths"
            assert (name.startswith("band") or name in ("contacts",) or name.endswith("error")
                    or name.startswith("max_") or "unit" in v.attrs), f"{run}: {name}/value has no unit"
            out[name] = (s[()], t[()], v[()])
    return out

one = series("one")
s = one["kinetic_energy_translational"][0]
assert np.all(np.diff(s) > 0) and np.all(s % s[1] == 0), "rows not on the step grid"
print(f"1. one: {len(one)} observables, {len(s)} rows every {s[1]} steps")

p1, p2, cut = series("p1"), series("p2"), series("cut")
for name in EXACT:
    a, b = p1[name], p2[name]
    assert a[0].tolist() == b[0].tolist(), f"{name}: steps differ between 1 and 2 ranks"
    assert a[2].tobytes() == b[2].tobytes(), f"{name}: 1 and 2 ranks differ: {np.max(np.abs(a[2]-b[2]))}"
for name in ROUNDOFF:
    a, b = p1[name][2], p2[name][2]
    assert np.allclose(a, b, rtol=1e-9, atol=1e-12 * np.max(np.abs(a))), f"{name}: 1 and 2 ranks differ"
print(f"2. 1 and 2 ranks: {len(EXACT)} observables the same bits over {len(p1['contacts'][0])} rows, the energy balance to 1e-9")

first = int(h5py.File("cut_first.h5", "r")["run"].attrs["step"])
for name in EXACT + ROUNDOFF:
    a, c = p2[name], cut[name]
    assert len(set(c[0].tolist())) == len(c[0]), f"{name}: the cut run has a step twice"
    assert a[0].tolist() == c[0].tolist(), f"{name}: the cut run's steps differ from the unbroken run's"
    if name in EXACT:
        assert a[2].tobytes() == c[2].tobytes(), f"{name}: the cut run's values differ"
    else:
        assert np.allclose(a[2], c[2], rtol=1e-9, atol=1e-12 * np.max(np.abs(a[2])))
print(f"3. stopped at step {first}, continued, continued again from there: the unbroken run's series, each step once")

st, _, tr = one["torque_rotating_part"]
ts = one["torque_static_part"][2]
settle_end = json.load(open("one/run.json"))["protocol"]["settle"]["steps"]
rest = st < settle_end - 1000
shear = st > settle_end
scale = np.max(np.abs(tr[shear]))
assert np.max(np.abs(tr[rest])) < 1e-9 * scale and np.max(np.abs(ts[rest])) < 1e-9 * scale, \
    f"at rest the torques are not ~0: {np.max(np.abs(tr[rest]))}, {np.max(np.abs(ts[rest]))} (shear scale {scale})"
assert np.mean(tr[shear] < 0) > 0.95 and np.mean(ts[shear] > 0) > 0.9, "under shear the torques have not opposite signs"
late = np.where(shear)[0]
late = late[2 * len(late) // 3:]
m_rot, m_sta, m_sum = tr[late].mean(), ts[late].mean(), (tr[late] + ts[late]).mean()
print(f"4. at rest |torque| < {max(np.max(np.abs(tr[rest])), np.max(np.abs(ts[rest]))):.1e} N m; shear: rotating "
      f"{m_rot:.3e}, static {m_sta:.3e}, sum {m_sum:.2e} N m over the last third")
assert abs(m_sum) < 0.25 * min(abs(m_rot), abs(m_sta)), "in steady shear the torques do not balance"
PY

out=$("$SBDEM_BIN" run cell.toml --out bad --set output.observables_interval=-0.1 2>&1)
rc=$?
[[ $rc -eq 2 && ! -e bad ]] || fail "a negative observables_interval: exit $rc (want 2, nothing written): $out"
grep -q "output.observables_interval" <<<"$out" || fail "the refusal does not name the key: $out"
echo "5. $out"
echo "observables: ok ($SECONDS s)"
