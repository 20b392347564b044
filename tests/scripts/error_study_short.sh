#!/usr/bin/env bash
# tools/error_study --short end to end on the tiny cell (tests/data/hostile_tiny.toml, 3 replicas,
# 27 runs of about a second each; about 2 minutes in all on a loaded 2-core machine), so that the replica study of issue 26
# cannot rot. Checks:
#   1. it exits 0; error_vs_runtime.csv has the columns cell, quantity, axis, value,
#      cpu_seconds, measured_error, stated_error, replicas, flagged_replicas, mean first and one
#      row per quantity, axis and value (3 windows + 4 axes x 2 values, 6 quantities: 66 rows);
#      the baseline has finite measured errors of mu, p, nu from 3 replicas; every stated error is
#      either given or its replicas are counted as flagged; the window chain's CPU seconds grow
#      (cumulative); the finest dt carries no bias and the coarser one does; the PNGs are PNGs;
#   2. a second invocation runs nothing (every run is complete) and writes the same CSV;
#   3. --restate rewrites every run's fields.h5 from its checkpoint without a step (the tool
#      checks steps before = after and no step stepped; record.json says so), and with the same
#      binary the CSV's errors are unchanged; cpu_seconds is then the process's CPU time less
#      its restate's (start-up and output without a step);
#   4. a run that fails (a wrapper of sbdem that fails the 2-diameter bins) is reported and the
#      others go on: exit 1 naming the failed runs; SIGTERM while a run is in progress stops the
#      tool with exit 3, and the same command then finishes the study.
# Needs SBDEM_BIN (sbdem), as ctest sets it.
set -uo pipefail
: "${SBDEM_BIN:?SBDEM_BIN must point at the sbdem executable}"
src="${SBDEM_SOURCE_DIR:-$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)}"
py=/usr/bin/python3
tool="$src/tools/error_study"
fail() { echo "FAIL: $*" >&2; exit 1; }
t0=$SECONDS

out="$PWD/error_study_short"
rm -rf "$out" "$PWD/es_fail" "$PWD/es_stop" "$PWD/fake_bin"
"$py" "$tool" --short --out "$out" --bin "$SBDEM_BIN" >"$out.log" 2>&1
rc=$?
[[ $rc == 0 ]] || { tail -30 "$out.log" >&2; fail "tools/error_study --short exited $rc (log $out.log)"; }
echo "tools/error_study --short: $((SECONDS - t0)) s"
for png in error_vs_runtime_band error_vs_runtime_more window dt_bias; do
  [[ "$(head -c 4 "$out/$png.png" 2>/dev/null | tail -c 3)" == PNG ]] || fail "$out/$png.png missing or not a PNG"
done

check_csv() {
"$py" - "$out" <<'PY'
import csv, json, math, sys
out = sys.argv[1]
bad = []
def check(ok, msg):
    if not ok:
        bad.append(msg)
with open(f"{out}/error_vs_runtime.csv") as f:
    header = f.readline().strip().split(",")
    f.seek(0)
    rows = list(csv.DictReader(f))
first = ["cell", "quantity", "axis", "value", "cpu_seconds", "measured_error", "stated_error", "replicas",
         "flagged_replicas", "mean"]
check(header[:len(first)] == first, f"header {header}")
num = lambda x: float(x) if x != "" else math.nan
axes = {"window_degrees": [5, 15, 35], "dt_fraction": [25, 50], "bin_diameters": [1, 2],
        "sample_interval": [0.002, 0.008], "wedge_degrees": [45, 90]}
qs = ["mu", "p", "nu", "F_dev", "R_c", "W"]
check(len(rows) == 66, f"{len(rows)} rows, not 66")
for axis, values in axes.items():
    for v in values:
        for q in qs:
            r = [x for x in rows if x["axis"] == axis and x["quantity"] == q and abs(num(x["value"]) - v) < 1e-12]
            check(len(r) == 1, f"{axis} {v} {q}: {len(r)} rows")
for r in rows:
    check(r["cell"] == "hostile_tiny", f"cell {r['cell']}")
    check(num(r["cpu_seconds"]) > 0, f"cpu_seconds {r}")
    n, fl = int(r["replicas"]), int(r["flagged_replicas"])
    check(0 <= fl <= n <= 3, f"replicas {n}, flagged {fl}: {r}")
    if n >= 2:
        check(math.isfinite(num(r["measured_error"])), f"no measured error with {n} replicas: {r}")
    check(math.isfinite(num(r["stated_error"])) == (fl < n) or n == 0, f"stated error vs flagged: {r}")
    check(r["stepped_with"] and r["fields_written_by"] or n == 0, f"no git describe: {r}")
base = [r for r in rows if r["axis"] == "dt_fraction" and r["value"] == "50.0"]
for r in base:
    if r["quantity"] in ("mu", "p", "nu", "R_c"):
        check(r["replicas"] == "3" and num(r["measured_error"]) > 0, f"baseline {r['quantity']}: {r}")
for q in qs:
    w = sorted((r for r in rows if r["axis"] == "window_degrees" and r["quantity"] == q), key=lambda r: num(r["value"]))
    cpu = [num(r["cpu_seconds"]) for r in w]
    check(cpu == sorted(cpu) and cpu[0] < cpu[-1], f"window chain CPU seconds not cumulative: {cpu}")
    d = {r["value"]: r for r in rows if r["axis"] == "dt_fraction" and r["quantity"] == q}
    check(d["50.0"]["bias"] == "", f"the finest dt has a bias: {d['50.0']}")
    if q in ("mu", "p", "nu"):
        check(d["25.0"]["bias"] != "", f"dt 25 has no bias of {q}")
summ = json.load(open(f"{out}/summary.json"))
check(summ.get("band_point_m") is not None, "no band-centre point in summary.json")
for m in bad:
    print("FAIL:", m)
sys.exit(1 if bad else 0)
PY
}
check_csv || fail "error_vs_runtime.csv of tools/error_study --short is not right (above)"
cut -d, -f1-4,6-10 "$out/error_vs_runtime.csv" >"$out.first.csv"

# 2. resumable: nothing to run the second time
"$py" "$tool" --short --out "$out" --bin "$SBDEM_BIN" >"$out.again.log" 2>&1 || fail "second invocation failed ($out.again.log)"
grep -q "0 runs made, 27 already there, 0 missing" "$out.again.log" || { tail -3 "$out.again.log"; fail "the second invocation ran again"; }
cmp -s "$out.first.csv" <(cut -d, -f1-4,6-10 "$out/error_vs_runtime.csv") || fail "the second invocation wrote another CSV"

# 3. --restate: no step, same fields with the same binary
"$py" "$tool" --short --out "$out" --bin "$SBDEM_BIN" --restate >"$out.restate.log" 2>&1 || {
  tail -20 "$out.restate.log"; fail "--restate failed ($out.restate.log)"; }
n_ok=$(grep -c "restate .* ok (" "$out.restate.log")
[[ $n_ok == 21 ]] || { grep restate "$out.restate.log" | head; fail "--restate: $n_ok of 21 runs restated ok"; }
"$py" - "$out/runs" <<'PY' || fail "record.json does not record the restates"
import glob, json, sys
recs = [json.load(open(p)) for p in glob.glob(f"{sys.argv[1]}/**/record.json", recursive=True)]
shear = [r for r in recs if r["kind"] != "packing"]
assert len(shear) == 21, len(shear)
for r in shear:
    e = r["restated"][-1]
    assert e["ok"] and e["steps_stepped"] == 0 and e["steps_before"] == e["steps_after"] == r["steps"], e
PY
"$py" - "$out/error_vs_runtime.csv" <<'PY' || fail "after --restate cpu_seconds is not the process CPU less the restate's"
import csv, sys
rows = list(csv.DictReader(open(sys.argv[1])))
assert all(r["cpu_method"] == "process CPU less its restate's" for r in rows if r["replicas"] != "0"), rows[0]
assert all(0 < float(r["cpu_seconds"]) <= float(r["process_cpu_seconds"]) for r in rows), rows[0]
PY
cmp -s "$out.first.csv" <(cut -d, -f1-4,6-10 "$out/error_vs_runtime.csv") || {
  diff "$out.first.csv" <(cut -d, -f1-4,6-10 "$out/error_vs_runtime.csv") | head; fail "--restate with the same binary changed the errors"; }

# 4. a failing run is reported, the rest goes on; SIGTERM stops, the same command continues
mkdir -p "$PWD/fake_bin"
cat >"$PWD/fake_bin/sbdem" <<EOF
#!/usr/bin/env bash
for a in "\$@"; do [[ \$a == averaging.dr=0.0044 ]] && { echo "fake failure" >&2; exit 1; }; done
exec "$SBDEM_BIN" "\$@"
EOF
chmod +x "$PWD/fake_bin/sbdem"
# (copies of the study without its dt 25 and 2-diameter runs: only those run again)
for d in es_fail es_stop; do
  mkdir -p "$PWD/$d" && cp -r "$out/runs" "$PWD/$d/runs" && rm -rf "$PWD/$d/runs/dt_fraction_25" "$PWD/$d/runs/bin_diameters_2"
done
"$py" "$tool" --short --out "$PWD/es_fail" --bin "$PWD/fake_bin/sbdem" >"$PWD/es_fail.log" 2>&1
rc=$?
[[ $rc == 1 ]] || { tail -20 "$PWD/es_fail.log"; fail "a failed run: exit $rc, not 1"; }
[[ $(grep -c "failed: bin_diameters 2 seed" "$PWD/es_fail.log") == 3 ]] || fail "the failed runs are not named ($PWD/es_fail.log)"
grep -q "6 runs made, 21 already there, 3 missing" "$PWD/es_fail.log" || { tail -5 "$PWD/es_fail.log"; fail "not 6 runs made, 3 missing"; }
grep -q "dt_fraction 25 seed 2 .* s (stepping" "$PWD/es_fail.log" || fail "the study did not go on after the failure"

cat >"$PWD/fake_bin/slow" <<EOF
#!/usr/bin/env bash
sleep 60
exec "$SBDEM_BIN" "\$@"
EOF
chmod +x "$PWD/fake_bin/slow"
"$py" "$tool" --short --out "$PWD/es_stop" --bin "$PWD/fake_bin/slow" >"$PWD/es_stop.log" 2>&1 &
pid=$!
# SIGTERM once a run is in progress (its "[i/n] ..." line is out; a loaded host may take
# seconds to import numpy before the tool is ready for signals)
for _ in $(seq 1 600); do grep -q '^\[[0-9]*/' "$PWD/es_stop.log" 2>/dev/null && break; sleep 0.1; done
sleep 1
kill -TERM $pid
wait $pid
rc=$?
[[ $rc == 3 ]] || { cat "$PWD/es_stop.log"; fail "SIGTERM: exit $rc, not 3"; }
grep -q "run the same command again to continue" "$PWD/es_stop.log" || fail "SIGTERM: no word on how to continue"
"$py" "$tool" --short --out "$PWD/es_stop" --bin "$SBDEM_BIN" >"$PWD/es_stop2.log" 2>&1 || {
  tail "$PWD/es_stop2.log"; fail "continuing after SIGTERM failed"; }
grep -q "6 runs made, 21 already there, 0 missing" "$PWD/es_stop2.log" || fail "continuing after SIGTERM: $(tail -1 "$PWD/es_stop2.log")"

rm -rf "$out/runs" "$PWD/es_fail/runs" "$PWD/es_stop/runs"
echo "PASS: tools/error_study --short ($((SECONDS - t0)) s)"
