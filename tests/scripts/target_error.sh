#!/usr/bin/env bash
# averaging.target_rel_error (issue 26, item 5): a run that ends once band mu's stated error is
# as small as asked. The demo cell in a 45-degree wedge at 0.5 rev/s (five times its rate, so that the 32 independent
# samples a stated error needs come in about 10 s of one core; sampled every 2 ms, as at 0.1
# rev/s every 8 ms would be) with a 25 % target and room for 200 degrees. Checks:
#   1. 1 rank: exit 0, run.json completed with ended_early naming the key, errors.target reached
#      with a stated relative error at or below the target, the run ended well before its 200
#      degrees (fewer steps than the full run's), fields.h5 written; the progress line showed
#      the target;
#      continued (--restart) with 0.01 for 2 more degrees, it says how far to go and how;
#   2. 2 ranks end at the same step (the decision is collective; the fields agree to round-off);
#   3. a target outside [0, 1) is refused by `sbdem check`, exit 2, naming the key.
# Needs SBDEM_BIN (sbdem) and SBDEM_MPIRUN (the project's mpirun wrapper), as ctest sets them.
set -uo pipefail
: "${SBDEM_BIN:?SBDEM_BIN must point at the sbdem executable}"
src="${SBDEM_SOURCE_DIR:-$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)}"
mpirun="${SBDEM_MPIRUN:-$src/tools/mpirun}"
py=/usr/bin/python3
fail() { echo "FAIL: $*" >&2; exit 1; }

sets=(--set geometry.rotation_hz=0.5 --set geometry.sector_degrees=45 --set time.rotation_degrees=200
  --set averaging.target_rel_error=0.25 --set averaging.interval=0.002
  --set output.progress_interval=0)  # a progress line every 50 steps, however fast the machine
run() {  # run NRANKS DIR
  rm -rf "$2"
  "$mpirun" -np "$1" "$SBDEM_BIN" run "$src/inputs/demo.toml" --out "$2" "${sets[@]}" >"$2.log" 2>&1
  local rc=$?
  [[ $rc == 0 ]] || { tail -20 "$2.log" >&2; fail "$1 rank(s): sbdem exited $rc (log $2.log)"; }
}

run 1 np1
grep -q "target mu 25%" np1.log || fail "the progress line does not show the target"
grep -q "averaging.target_rel_error 0.25 reached" np1.log || fail "no 'reached' line on the terminal"
[[ -s np1/fields.h5 ]] || fail "np1/fields.h5 missing"
"$py" - np1/run.json <<'PY' || fail "np1/run.json does not show the target reached (above)"
import json, math, sys
j = json.load(open(sys.argv[1]))
t = j["errors"]["target"]
assert j["completed"] is True and j["exit_status"] == 0, (j["completed"], j["exit_status"])
assert "averaging.target_rel_error" in j["ended_early"], j["ended_early"]
assert t["reached"] is True and t["target_rel_error"] == 0.25, t
assert t["rel_error_mu"] is not None and 0 < t["rel_error_mu"] <= 0.25, t
assert t["basis"].startswith("this run's stated error"), t["basis"]
# 200 degrees at 0.5 rev/s with its spin-up would be about 1.1 s of shear; it ended well before
sim = j["simulated_time_s"]
assert t["window_degrees"] < 150, t["window_degrees"]
print(f"ended at {sim:.3f} s simulated after {t['window_degrees']:.1f} degrees of averaging, "
      f"band mu's relative error {t['rel_error_mu']:.3g} (target 0.25), {j['steps']} steps")
PY

# 1b. continued with a target it cannot reach in 2 more degrees: it says how far to go, with a
#     command that sets time.rotation_degrees once
rm -rf np1b && cp -r np1 np1b
"$SBDEM_BIN" run "$src/inputs/demo.toml" --out np1b --restart np1b/checkpoint.h5 \
  --set geometry.rotation_hz=0.5 --set geometry.sector_degrees=45 --set averaging.target_rel_error=0.01 \
  --set averaging.interval=0.002 \
  --set time.rotation_degrees=72 >np1b.log 2>&1 || { tail np1b.log >&2; fail "continuation exited $?"; }
line=$(grep "target_rel_error 0.01 not reached" np1b.log) || fail "no 'not reached' line: $(tail -3 np1b.log)"
[[ "$line" == *"continue with: sbdem run"*"--restart"* ]] || fail "no continuation command: $line"
[[ $(grep -o "time.rotation_degrees=" <<<"$line" | wc -l) == 1 ]] || fail "rotation_degrees set twice: $line"
"$py" -c "import json,sys; t=json.load(open('np1b/run.json'))['errors']['target']; \
assert not t['reached'] and 'continue with' in t['not_reached'], t" || fail "np1b/run.json target (above)"

run 2 np2
"$py" - np1/run.json np2/run.json <<'PY' || fail "1 and 2 ranks ended differently (above)"
import json, sys
a, b = (json.load(open(p)) for p in sys.argv[1:3])
assert a["steps"] == b["steps"], (a["steps"], b["steps"])
ta, tb = a["errors"]["target"], b["errors"]["target"]
# the fields agree to round-off across rank counts (the order of the sums; tests/mpi_averaging)
for k in ("rel_error_mu", "window_degrees"):
    assert abs(ta[k] - tb[k]) <= 1e-12 * abs(ta[k]), (k, ta[k], tb[k])
assert ta["reached"] and tb["reached"], (ta, tb)
print(f"1 and 2 ranks: both ended at step {a['steps']}")
PY

"$SBDEM_BIN" check "$src/inputs/demo.toml" --set averaging.target_rel_error=1.5 >bad.log 2>&1
rc=$?
[[ $rc == 2 ]] || fail "target_rel_error = 1.5: exit $rc, expected 2"
grep -q "averaging.target_rel_error" bad.log || fail "the refusal does not name the key: $(cat bad.log)"
echo "PASS"
