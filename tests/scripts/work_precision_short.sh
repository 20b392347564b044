#!/usr/bin/env bash
# tools/work_precision --short on one rank, end to end (about a minute to a minute and a half),
# so that the study cannot rot again (issue 26). Checks:
#   1. it exits 0; the packing settled by the scene's own criterion (run.json protocol.settle),
#      with no settling time given on the command line;
#   2. work_precision.csv, error_vs_runtime.csv (columns cell, quantity, axis, value,
#      cpu_seconds, measured_error, stated_error, replicas) and orders.csv hold the rows of the
#      short study, with finite values where a figure is measured;
#   3. the collision errors fall with dt at order 2 (deterministic: restitution for e < 1, the
#      contact time for every e; the undamped restitution error changes sign with the contact's
#      phase on the step grid and has no clean order);
#   4. the time axis is the stepping: it grows with the steps (the collision's finest dt costs
#      more than twice its coarsest, 5x the steps; start-up costs would make them equal), and
#      the demo runs' CPU seconds rise with their steps;
#   5. the three PNGs exist and are PNGs; --analyse-only on the same runs writes the same
#      error_vs_runtime.csv.
# Needs SBDEM_BIN (sbdem), as ctest sets it; SBDEM_MPIRUN is passed on but one rank needs none.
set -uo pipefail
: "${SBDEM_BIN:?SBDEM_BIN must point at the sbdem executable}"
src="${SBDEM_SOURCE_DIR:-$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)}"
py=/usr/bin/python3
fail() { echo "FAIL: $*" >&2; exit 1; }

out="$PWD/work_precision_short"
rm -rf "$out"
t0=$SECONDS
"$py" "$src/tools/work_precision" --short --ranks 1 --out "$out" --bin "$SBDEM_BIN" \
  ${SBDEM_MPIRUN:+--mpirun "$SBDEM_MPIRUN"} >"$out.log" 2>&1
rc=$?
[[ $rc == 0 ]] || { tail -30 "$out.log" >&2; fail "tools/work_precision --short exited $rc (log $out.log)"; }
echo "tools/work_precision --short: $((SECONDS - t0)) s"
grep -q settle_max "$out/runs/packing.cmd" && fail "the packing run sets a settling time: $(cat "$out/runs/packing.cmd")"
for png in collision shear averaging; do
  [[ -s "$out/$png.png" ]] || fail "$out/$png.png missing or empty"
  [[ "$(head -c 4 "$out/$png.png" | tail -c 3)" == PNG ]] || fail "$out/$png.png is not a PNG"
done

"$py" - "$out" <<'PY' || fail "the outputs of tools/work_precision --short are not right (above)"
import csv, json, math, sys
import numpy as np

out = sys.argv[1]
bad = []
def check(ok, msg):
    if not ok:
        bad.append(msg)
def rows(name):
    with open(f"{out}/{name}") as f:
        return list(csv.DictReader(f))
def num(x):
    return float(x) if x != "" else math.nan
def slope(x, y):
    return float(np.polyfit(np.log(x), np.log(y), 1)[0])

# The short study: e in (0.3, 0.875, 1), dt = t_c/{10, 20, 50}; 3 shear runs; 3 windows.
E, FRACS = ("0.3", "0.875", "1"), (10, 20, 50)
settle = json.load(open(f"{out}/runs/packing/run.json"))["protocol"]["settle"]
check(settle.get("settled") is True, f"the packing did not settle: {settle}")

evr = rows("error_vs_runtime.csv")
with open(f"{out}/error_vs_runtime.csv") as f:
    header = f.readline().strip()
check(header == "cell,quantity,axis,value,cpu_seconds,measured_error,stated_error,replicas", f"header {header}")
coll = [r for r in evr if r["cell"].startswith("verify_collision_e")]
shear = [r for r in evr if r["cell"] == "demo" and r["axis"] == "dt_fraction"]
avg = [r for r in evr if r["cell"] == "demo" and r["axis"] == "window_degrees"]
check((len(coll), len(shear), len(avg), len(evr)) == (18, 12, 9, 39),
      f"error_vs_runtime.csv: {len(coll)} collision, {len(shear)} shear, {len(avg)} window rows of {len(evr)}")
for r in evr:
    fin = all(math.isfinite(num(r[k])) and num(r[k]) > 0 for k in ("value", "cpu_seconds"))
    check(fin and r["replicas"] == "1", f"error_vs_runtime.csv row {r}")
    reference = r["axis"] == "dt_fraction" and r["cell"] == "demo" and r["value"] == "50"
    if r in coll or (r in shear and not reference):
        check(math.isfinite(num(r["measured_error"])), f"no measured error: {r}")
    if r["cell"] == "demo":
        # stated: positive, or NaN where the run flags its error (the short windows are too
        # short against the correlation time: issue 26 item 3), never 0
        st = num(r["stated_error"])
        check(math.isnan(st) or st > 0, f"a stated error that is neither positive nor flagged: {r}")

wp = rows("work_precision.csv")
check(len(wp) == 39, f"work_precision.csv has {len(wp)} rows, not 39")
for r in wp:
    check(all(math.isfinite(num(r[k])) for k in ("value", "steps", "cpu_s", "wall_s")), f"work_precision.csv row {r}")
c = [r for r in wp if r["study"] == "collision"]
for e in E:
    for q in ("restitution", "contact_time_s"):
        rs = sorted((r for r in c if r["quantity"] == q and f"{float(r['e']):g}" == e), key=lambda r: num(r["dt_s"]))
        check([int(r["dt_fraction"]) for r in rs] == sorted(FRACS, reverse=True), f"collision e = {e} {q}: {rs}")
        order = slope([num(r["dt_s"]) for r in rs], [abs(num(r["error"])) for r in rs])
        print(f"collision e = {e:<5} {q:<15} order in dt {order:.2f}")
        if e != "1" or q == "contact_time_s":
            check(1.7 < order < 2.4, f"collision e = {e}: the {q} error falls at order {order:.2f} in dt, not 2")
    one = {int(r["dt_fraction"]): r for r in c if r["quantity"] == "restitution" and f"{float(r['e']):g}" == e}
    ratio = num(one[50]["cpu_s"]) / num(one[10]["cpu_s"])
    print(f"collision e = {e:<5} CPU s {num(one[10]['cpu_s']):.3f} ({one[10]['steps']} steps) -> "
          f"{num(one[50]['cpu_s']):.3f} ({one[50]['steps']} steps)")
    check(ratio > 2.0, f"collision e = {e}: t_c/50 costs {ratio:.2f}x t_c/10 (5x the steps): fixed costs are timed")
    check(num(one[10]["cpu_s"]) < num(one[10]["run_wall_s"]), "the collision's CPU axis is not below its run time")
runs = {r["run"]: r for r in wp if r["study"] in ("shear", "averaging")}
steps = [num(r["steps"]) for r in runs.values()]
cpu = [num(r["cpu_s"]) for r in runs.values()]
s = slope(steps, cpu)
print(f"demo runs: CPU s against steps, log-log slope {s:.2f} over {len(runs)} runs")
check(len(runs) == 6 and s > 0.3, f"demo runs: CPU seconds do not grow with the steps (slope {s:.2f})")
check(num(runs["shear_f50"]["cpu_s"]) > num(runs["shear_f10"]["cpu_s"]), "shear t_c/50 costs no more than t_c/10")

orders = rows("orders.csv")
check(len(orders) == 6 + 4 + 3, f"orders.csv has {len(orders)} rows")
for msg in bad:
    print("FAIL:", msg)
sys.exit(1 if bad else 0)
PY

cp "$out/error_vs_runtime.csv" "$out.first.csv"
"$py" "$src/tools/work_precision" --short --ranks 1 --out "$out" --analyse-only >"$out.again.log" 2>&1 ||
  fail "tools/work_precision --short --analyse-only failed (log $out.again.log)"
cmp -s "$out.first.csv" "$out/error_vs_runtime.csv" || fail "--analyse-only wrote another error_vs_runtime.csv"
rm -rf "$out/runs"  # ~110 MB of sbdem runs; the reports stay
echo "PASS: tools/work_precision --short ($((SECONDS - t0)) s)"
