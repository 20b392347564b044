#!/usr/bin/env bash
# tools/sweep with a point that fails (issue 31): g = 1e4 on the tiny cell trips the overlap
# guard within a few dozen steps (exit 1, run.json "failed", a checkpoint of the last good
# state left behind). Such a point must be reported failed, never "interrupted, resumable":
#   1. --run: FAILED with exit code 1, the other point done, the sweep exits 1
#   2. --status: the failed point is 'failed' and counted ("1 failed"), nothing interrupted
#   3. --run again: the failed point is not started again (run.json untouched), exit 1
#   4. --run --retry-failed: it runs again, afresh (no restart from its checkpoint)
#   5. the Slurm path (--point, as an array task runs it, with a stand-in scontrol that records
#      its calls): a failed point returns 1 at once without --retry-failed; with it, it runs,
#      fails and does not requeue its task
# Needs SBDEM_BIN (sbdem) and SBDEM_MPIRUN (tools/mpirun), as ctest sets them.
set -uo pipefail
: "${SBDEM_BIN:?SBDEM_BIN must point at the sbdem executable}"
: "${SBDEM_MPIRUN:?SBDEM_MPIRUN must point at tools/mpirun}"
src="${SBDEM_SOURCE_DIR:-$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)}"
sweep="$src/tools/sweep"
py=/usr/bin/python3
export SBDEM_BIN SBDEM_MPIRUN

fail() { echo "FAIL: $*" >&2; exit 1; }
work="$PWD/sweep_failed"
rm -rf "$work"
mkdir -p "$work"
cd "$work" || exit 1

cat >s.toml <<EOF
[sweep]
name = "failing"
base = "$src/tests/data/sweep_tiny_cell.toml"
out = "out"
ranks = 1
jobs = 1
share_packing = false
[set]
"time.steps" = 300
[[point]]
name = "crushed"
"gravity.g" = 1e4
[[point]]
name = "fine"
"gravity.g" = 10.0
EOF

# 1. the first run
"$sweep" s.toml --run >run1.log 2>&1
rc=$?
cat run1.log
[[ $rc -eq 1 ]] || fail "a sweep with a failed point exited $rc, expected 1"
grep -q "FAILED crushed: exit code 1 (run-time failure)" run1.log || fail "the failing point was not reported FAILED"
grep -q "STOPPED crushed" run1.log && fail "the failing point was reported as stopped (resumable)"
grep -q "overlap" run1.log || fail "the failure report lacks sbdem's message (log tail)"
[[ -f out/crushed/checkpoint.h5 ]] || fail "the failed run left no checkpoint (the case of issue 31 needs one)"
"$py" -c "import json,sys; j=json.load(open('out/crushed/run.json')); sys.exit(0 if j.get('failed') and j.get('resumable') is False else 1)" ||
  fail "out/crushed/run.json does not say failed / not resumable"
"$py" -c "import json,sys; j=json.load(open('out/fine/run.json')); sys.exit(0 if j.get('completed') else 1)" ||
  fail "the good point did not finish"

# 2. status
st=$("$sweep" s.toml --status 2>&1)
echo "$st"
grep -Eq "^crushed +failed .*overlap" <<<"$st" || fail "--status does not show the point failed with its reason"
grep -q "2 points: 1 done, 1 failed" <<<"$st" || fail "--status does not count the failed point"
grep -q "interrupted" <<<"$st" && fail "--status calls something interrupted"

# 3. --run again: not retried
sum=$(md5sum out/crushed/run.json)
"$sweep" s.toml --run >run2.log 2>&1
rc=$?
cat run2.log
[[ $rc -eq 1 ]] || fail "the second --run exited $rc, expected 1 (a point failed)"
grep -q "start point crushed" run2.log && fail "the failed point was started again without --retry-failed"
grep -q "crushed: failed .*not run again" run2.log || fail "the second --run does not say why it skips the failed point"
[[ $(md5sum out/crushed/run.json) == "$sum" ]] || fail "the failed point's run.json changed"

# 4. --retry-failed: afresh
"$sweep" s.toml --run --retry-failed >run3.log 2>&1
rc=$?
cat run3.log
[[ $rc -eq 1 ]] || fail "--retry-failed exited $rc, expected 1 (it fails again)"
grep -q "start point crushed$" run3.log || fail "--retry-failed did not start the failed point afresh"
"$py" -c "import json,sys; a=json.load(open('out/crushed/attempt.json')); sys.exit(0 if a['restart'] is None and a['outcome'] == 'failed' else 1)" ||
  fail "the retried point restarted from its checkpoint, or is not failed"

# 5. the Slurm path: no requeue of a failed point
mkdir -p bin
cat >bin/scontrol <<EOF
#!/bin/sh
echo "scontrol \$*" >>"$work/scontrol.calls"
EOF
chmod +x bin/scontrol
out=$(PATH="$work/bin:$PATH" SLURM_JOB_ID=4242 SLURM_RESTART_COUNT=0 "$sweep" s.toml --point crushed 2>&1)
rc=$?
echo "$out"
[[ $rc -eq 1 ]] || fail "a Slurm task of a failed point exited $rc, expected 1"
grep -q "failed before .*not run again" <<<"$out" || fail "the task did not say the point failed before"
out=$(PATH="$work/bin:$PATH" SLURM_JOB_ID=4242 SLURM_RESTART_COUNT=0 SBDEM_SWEEP_RETRY_FAILED=1 \
  "$sweep" s.toml --point crushed 2>&1)
rc=$?
echo "$out"
[[ $rc -eq 1 ]] || fail "the retried Slurm task exited $rc, expected 1"
grep -q "crushed: exit code 1 (run-time failure) .*: failed" <<<"$out" || fail "the Slurm task did not report the failure"
[[ -e scontrol.calls ]] && fail "a failed point requeued its task: $(cat scontrol.calls)"
echo "sweep_failed: ok"
