#!/usr/bin/env bash
# Issue 29: tools/sbatch_run, the one-run Slurm job (DIR/job.sbatch), without a Slurm: squeue
# and scontrol are stand-ins on PATH (squeue prints the time left from a file, scontrol notes
# its arguments), the launcher is tools/mpirun -np 2 and the test plays Slurm's part.
#  1. The script as written by default: bash -n; --signal=B:TERM@120, --requeue, the time,
#     partition and account lines, srun --mpi=pmix --ntasks=2, the scene and the overrides.
#  2. One job, requeued once: a SIGTERM while far more than the margin is left is ignored;
#     then, the time left below the margin, SIGTERM makes the run checkpoint and stop (exit 3),
#     the job calls scontrol requeue JOB and exits 0; the requeued start continues from
#     DIR/checkpoint.h5 (the same overrides, a wall_limit backstop) and completes; one
#     log.txt with one restart line, an observables series with each step once, in order.
#  3. A start after completion does nothing (exit 0); a bad scene key is the job's exit 2,
#     never requeued.
set -uo pipefail
: "${SBDEM_BIN:?}" "${SBDEM_MPIRUN:?}" "${SBDEM_SOURCE_DIR:?}"
src=$SBDEM_SOURCE_DIR
py=/usr/bin/python3
fail() { echo "FAIL: $*" >&2; exit 1; }
rm -rf job fake defaults bad && mkdir -p fake
cell="$src/tests/data/sweep_tiny_cell.toml"

# 1. the default script
"$src/tools/sbatch_run" "$cell" --out defaults --time 01:00:00 --partition compute --account proj1 \
  --set time.steps=4000 >/dev/null || fail "sbatch_run refused its arguments"
s=defaults/job.sbatch
bash -n "$s" || fail "$s: not valid bash"
for want in '#SBATCH --signal=B:TERM@120' '#SBATCH --requeue' '#SBATCH --time=01:00:00' \
  '#SBATCH --partition=compute' '#SBATCH --account=proj1' '#SBATCH --ntasks=2' \
  'launch=(srun --mpi=pmix --ntasks=2)' "scene=$cell" 'sets=(--set time.steps=4000)' \
  'scontrol requeue' '--restart "$out/checkpoint.h5"'; do
  grep -qF -- "$want" "$s" || fail "$s lacks: $want"
done
"$src/tools/sbatch_run" "$src/no_such.toml" --out defaults >/dev/null 2>&1 && fail "a missing scene was accepted"

# 2. one job, stopped near its limit and requeued
cat >fake/squeue <<SH
#!/bin/sh
cat "$PWD/fake/left"
SH
cat >fake/scontrol <<SH
#!/bin/sh
echo "\$*" >>"$PWD/fake/scontrol.log"
SH
chmod +x fake/squeue fake/scontrol
echo "10:00" >fake/left
"$src/tools/sbatch_run" "$cell" --out job --signal-seconds 20 --mpirun "$SBDEM_MPIRUN" \
  --sbdem "$SBDEM_BIN" --set time.steps=20000 --set output.checkpoint_interval=0.002 \
  --set output.observables_interval=0.0005 >/dev/null ||
  fail "sbatch_run (job)"
export PATH="$PWD/fake:$PATH" SLURM_JOB_ID=123 SLURM_RESTART_COUNT=0
SECONDS=0
bash job/job.sbatch >job1.out 2>&1 &
pid=$!
# Each signal waits for the event it needs, never for a time: 20,000 steps last seconds on
# the fastest machine (2,621 took 0.3 s in CI), far longer than these polls.
waitfor() {  # waitfor WHAT TEST...: poll up to 60 s
  local what=$1; shift
  for _ in $(seq 1200); do "$@" && return 0; kill -0 "$pid" 2>/dev/null || break; sleep 0.05; done
  cat job1.out; fail "$what"
}
waitfor "the run did not start" test -s job/log.txt
kill -TERM "$pid"  # an early SIGTERM, 600 s left: ignored
waitfor "the early SIGTERM was not answered" grep -q 'not the time limit' job1.out
waitfor "no checkpoint.h5 within 60 s" test -f job/checkpoint.h5
echo "0:15" >fake/left
kill -TERM "$pid"  # the time limit's warning
wait "$pid"
rc=$?
cat job1.out
((rc == 0)) || fail "the first start exited $rc, not 0 after requeueing"
grep -q 'not the time limit' job1.out || fail "the early SIGTERM was not ignored"
grep -qx 'requeue 123' fake/scontrol.log || fail "no scontrol requeue 123"
grep -q '"resumable": true' job/run.json || fail "run.json of the stopped run is not resumable"
echo "first start: $SECONDS s"
echo "30:00" >fake/left
SLURM_RESTART_COUNT=1 bash job/job.sbatch >job2.out 2>&1
rc=$?
cat job2.out
((rc == 0)) || fail "the requeued start exited $rc"
grep -q -- '--restart .*job/checkpoint.h5.*time.steps=20000.*output.wall_limit=1780' job2.out ||
  fail "the requeued start did not continue the checkpoint with the same overrides and the backstop"
grep -q '"completed": true' job/run.json || fail "run.json does not say completed"
((1 == $(wc -l <fake/scontrol.log))) || fail "requeued more than once"
((1 == $(grep -c '^==== sbdem restart' job/log.txt))) || fail "log.txt lacks its one restart line"
"$py" - <<'PY' || fail "the observables series does not continue across the restart"
import h5py, numpy as np
with h5py.File("job/observables.h5", "r") as f:
    s = f["observables/kinetic_energy_translational/step"][()]
    t = f["observables/kinetic_energy_translational/time"][()]
assert len(s) > 10 and np.all(np.diff(s) > 0) and np.all(np.diff(t) > 0), (len(s), s)
print(f"observables: {len(s)} rows, steps {s[0]}..{s[-1]}, each once, in order")
PY
echo "requeued start: $SECONDS s"

# 3. nothing to do after completion; a failure is the job's status
SLURM_RESTART_COUNT=2 bash job/job.sbatch >job3.out 2>&1 || { cat job3.out; fail "a start after completion failed"; }
grep -q 'nothing to do' job3.out || fail "a start after completion ran again"
"$src/tools/sbatch_run" "$cell" --out bad --mpirun "$SBDEM_MPIRUN" --sbdem "$SBDEM_BIN" \
  --set time.no_such_key=1 >/dev/null || fail "sbatch_run (bad)"
bash bad/job.sbatch >bad.out 2>&1
rc=$?
((rc == 2)) || { cat bad.out; fail "a bad scene key gave the job exit $rc, not sbdem's 2"; }
((1 == $(wc -l <fake/scontrol.log))) || fail "a failed run was requeued"
echo "sbatch_run: ok ($SECONDS s)"
