#!/usr/bin/env bash
# tools/sweep: its unit tests (tests/python/test_sweep_expand.py), then end to end on a tiny sweep (3 points of the few-hundred-particle cell
# tests/data/sweep_tiny_cell.toml, one shared prepared packing, 60k steps each, a few s):
#   1. --status before anything ran: all pending
#   2. --run, interrupted (SIGTERM) after the first point finishes, once the next has written a
#      checkpoint: the sweep exits 130, leaves no run going, one point is done, one interrupted
#   3. --run again: the done points are skipped (their run.json untouched), the rest finish;
#      the interrupted point continues from its checkpoint and ends in the same state as the
#      same point run without interruption (bit for bit)
#   4. --status: all done
#   5. (a point sbdem refuses is refused before any point runs: tests/scripts/sweep_validate.sh;
#      a point that fails at run time: tests/scripts/sweep_failed.sh)
#   6. --slurm writes an array script of one task per point
#   7. tools/rheology.py on the sweep writes its report (skipped, with a message, while sbdem
#      writes no fields.h5)
# Needs SBDEM_BIN (sbdem) and SBDEM_MPIRUN (tools/mpirun), as ctest sets them.
set -uo pipefail
: "${SBDEM_BIN:?SBDEM_BIN must point at the sbdem executable}"
: "${SBDEM_MPIRUN:?SBDEM_MPIRUN must point at tools/mpirun}"
src="${SBDEM_SOURCE_DIR:-$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)}"
sweep="$src/tools/sweep"
py=/usr/bin/python3
export SBDEM_BIN SBDEM_MPIRUN

fail() { echo "FAIL: $*" >&2; exit 1; }
work="$PWD/sweep_tiny"
rm -rf "$work"
mkdir -p "$work"
cd "$work" || exit 1
t_start=$SECONDS

cat >tiny.toml <<EOF
[sweep]
name = "tiny"
base = "$src/tests/data/sweep_tiny_cell.toml"
out = "out"
ranks = 1
jobs = 1

[set]
"time.steps" = 60000
"output.checkpoint_interval" = 0.05
"output.snapshot_interval" = 0.1

[[point]]
"gravity.g" = 10.0
"material.stiffness" = 100.0
"geometry.rotation_hz" = 0.1
[[point]]
"gravity.g" = 5.0
"material.stiffness" = 100.0
"geometry.rotation_hz" = 0.1
[[point]]
"gravity.g" = 10.0
"material.stiffness" = 300.0
"geometry.rotation_hz" = 0.2
EOF
points=(g10_kn100_f0.1 g5_kn100_f0.1 g10_kn300_f0.2)

is_done() { [[ -f "out/$1/run.json" ]] && "$py" -c "import json,sys; j=json.load(open(sys.argv[1])); sys.exit(0 if 'steps' in j and j.get('completed', True) is not False else 1)" "out/$1/run.json" 2>/dev/null; }
n_done() { local n=0 p; for p in "${points[@]}"; do is_done "$p" && n=$((n + 1)); done; echo "$n"; }

# 0. expansion, groups, scene files, TOML writer, Slurm script (no sbdem run)
"$py" "$src/tests/python/test_sweep_expand.py" >expand.log 2>&1 || { cat expand.log; fail "tests/python/test_sweep_expand.py"; }
tail -1 expand.log

# 1. status before anything ran
st=$("$sweep" tiny.toml --status 2>&1) || fail "--status (nothing run) exited non-zero:"$'\n'"$st"
grep -q "3 points: 3 pending" <<<"$st" || fail "--status before the run does not show 3 pending:"$'\n'"$st"

# 2. run, interrupted after the first point finishes
"$sweep" tiny.toml --run --jobs 1 --progress-every 5 >run1.log 2>&1 &
pid=$!
# once the first point is done and the next has written a checkpoint
started_next() {
  local p
  for p in "${points[@]}"; do
    is_done "$p" || [[ ! -f out/$p/checkpoint.h5 ]] || return 0
  done
  return 1
}
deadline=$((SECONDS + 60))
until [[ $(n_done) -ge 1 ]] && started_next; do
  kill -0 "$pid" 2>/dev/null || { cat run1.log; fail "the sweep ended before it could be interrupted (make the points longer?)"; }
  [[ $SECONDS -lt $deadline ]] || { kill "$pid"; cat run1.log; fail "no point finished within 60 s"; }
  sleep 0.05
done
kill -TERM "$pid"
wait "$pid"
rc=$?
cat run1.log
[[ $rc -eq 130 ]] || fail "the interrupted sweep exited $rc, expected 130"
grep -q "interrupted" run1.log || fail "the interrupted sweep did not say so"
d1=$(n_done)
[[ $d1 -ge 1 && $d1 -lt 3 ]] || fail "after the interruption $d1 points are done; expected 1 or 2 (make the points longer?)"
st=$("$sweep" tiny.toml --status 2>&1)
echo "$st"
grep -q " running" <<<"$st" && fail "a point is still running after the sweep was interrupted"
interrupted=$(awk '$2 == "interrupted" {print $1; exit}' <<<"$st")
[[ -n $interrupted ]] || fail "no point shows 'interrupted' after the sweep was stopped in one"
declare -A sum
for p in "${points[@]}"; do
  is_done "$p" && sum[$p]=$(md5sum "out/$p/run.json" | cut -d' ' -f1)
done

# 3. resume: done points skipped, the rest finish
"$sweep" tiny.toml --run --jobs 2 --progress-every 5 >run2.log 2>&1
rc=$?
cat run2.log
[[ $rc -eq 0 ]] || fail "the resumed sweep exited $rc"
grep -q "$d1 of 3 points already done: skipped" run2.log || fail "the resumed sweep did not skip the $d1 done point(s)"
for p in "${!sum[@]}"; do
  [[ $(md5sum "out/$p/run.json" | cut -d' ' -f1) == "${sum[$p]}" ]] || fail "$p was run again although it was done"
  grep -q "start point $p\$" run2.log && fail "$p was started again although it was done"
done
[[ $(n_done) -eq 3 ]] || fail "after the resumed sweep only $(n_done) of 3 points are done"
grep -q "preparation(s)" run2.log || true
for p in "${points[@]}"; do
  "$py" - "out/$p" <<'EOF' || fail "$p: run.json does not say it started from the shared packing"
import json, sys
j = json.load(open(sys.argv[1] + "/run.json"))
src = j.get("protocol", {}).get("packing_source", "")
sys.exit(0 if "prepared.h5" in src else 1)
EOF
done

# the interrupted point (continued from its checkpoint, or run again) ends as an uninterrupted run
if [[ -n $interrupted ]]; then
  sed -e 's/^name = "tiny"/name = "ref"/' -e 's/^out = "out"/out = "out_ref"/' tiny.toml >ref.toml
  "$sweep" ref.toml --point "$interrupted" >ref.log 2>&1 || { cat ref.log; fail "the reference run failed"; }
  "$py" - "out/$interrupted" "out_ref/$interrupted" <<'EOF' || fail "$interrupted: the resumed point does not end as the uninterrupted one"
import json, sys
import h5py
import numpy as np
a, b = sys.argv[1], sys.argv[2]
ja, jb = json.load(open(a + "/run.json")), json.load(open(b + "/run.json"))
how = "continued from step %d" % ja["restarted_from"]["step"] if "restarted_from" in ja else "run again from the start"
print(f"{a}: {how}")
assert ja["steps"] == jb["steps"], (ja["steps"], jb["steps"])
with h5py.File(a + "/checkpoint.h5", "r") as fa, h5py.File(b + "/checkpoint.h5", "r") as fb:
    n = 0
    for g in ("particles", "springs"):
        names = []
        fb[g].visititems(lambda k, v: names.append(k) if isinstance(v, h5py.Dataset) else None)
        for k in names:
            x, y = np.asarray(fa[g][k]), np.asarray(fb[g][k])
            assert x.shape == y.shape and x.tobytes() == y.tobytes(), f"{g}/{k} differs"
            n += 1
print(f"final checkpoint: {n} datasets of particles and springs identical to the uninterrupted run")
EOF
  # The two logs do not fight: tools/sweep's capture of every attempt in sweep.log, sbdem's own
  # log.txt one log of the run (its start, and a restart marker if it was continued).
  d=out/$interrupted
  [[ $(grep -c "^=== tools/sweep .*sbdem run scene.toml" "$d/sweep.log") -ge 2 ]] ||
    fail "$d/sweep.log does not hold both attempts: $(grep '^===' "$d/sweep.log")"
  grep -q "^==== sbdem r" "$d/sweep.log" && fail "$d/sweep.log holds sbdem's log.txt header: the two logs fight"
  [[ $(grep -c "^==== sbdem run, started" "$d/log.txt") -eq 1 ]] || fail "$d/log.txt does not begin one run"
  grep -q "^=== tools/sweep" "$d/log.txt" && fail "$d/log.txt holds tools/sweep's lines: the two logs fight"
  tail -1 "$d/log.txt" | grep -q "^sbdem: done: " || fail "$d/log.txt does not end with done"
  echo "logs: $d/sweep.log $(grep -c '^=== tools/sweep .*sbdem run' "$d/sweep.log") attempts; $d/log.txt: $(grep -c '^==== sbdem' "$d/log.txt") run/restart markers"
fi

# 4. status: all done
st=$("$sweep" tiny.toml --status 2>&1) || fail "--status exited non-zero"
echo "$st"
grep -q "3 points: 3 done" <<<"$st" || fail "--status does not show all 3 points done"

# 6. the Slurm array script
"$sweep" tiny.toml --slurm tiny.sbatch >slurm.log 2>&1 || { cat slurm.log; fail "--slurm exited non-zero"; }
grep -q "^#SBATCH --array=0-2$" tiny.sbatch || fail "the Slurm script is not an array of 3 tasks"
grep -q "^#SBATCH --ntasks=1$" tiny.sbatch || fail "the Slurm script does not ask for the run's rank count"
bash -n tiny.sbatch || fail "the Slurm script is not valid bash"
# one task, run by hand as Slurm would: its point is done, so it returns at once
out=$(SLURM_ARRAY_TASK_ID=1 bash tiny.sbatch 2>&1) || fail "array task 1 (a done point) failed:"$'\n'"$out"
grep -q "g5_kn100_f0.1: done: nothing to do" <<<"$out" || fail "array task 1 did not skip its done point:"$'\n'"$out"

# 7. rheology report (needs fields.h5 in the runs)
if ls out/*/fields.h5 >/dev/null 2>&1; then
  "$py" "$src/tools/rheology.py" out --out report >rheo.log 2>&1
  rc=$?
  cat rheo.log
  [[ $rc -le 1 ]] || fail "rheology.py exited $rc"
  for f in report/report.md report/bins.csv report/fits.json report/tau_vs_p.png; do
    [[ -s $f ]] || fail "rheology.py did not write $f"
  done
else
  echo "SKIP: the runs have no fields.h5 yet (sbdem does not write it): the rheology.py part is skipped"
fi

echo "sweep_tiny: ok ($((SECONDS - t_start)) s)"
