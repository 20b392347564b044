#!/usr/bin/env bash
# tools/sweep checks every point's scene with `sbdem check` before any point runs (issue 31): a
# typo'd key or a bad value in [set] or a [[point]] is refused with exit 2, naming the point,
# the key and where in the sweep file it is, for --run, --slurm and the plain write of the
# point directories; nothing is run or written (no output root, no Slurm script). A sweep
# whose points are all good still runs (its points check in well under a second each).
# Needs SBDEM_BIN (sbdem) and SBDEM_MPIRUN (tools/mpirun), as ctest sets them.
set -uo pipefail
: "${SBDEM_BIN:?SBDEM_BIN must point at the sbdem executable}"
: "${SBDEM_MPIRUN:?SBDEM_MPIRUN must point at tools/mpirun}"
src="${SBDEM_SOURCE_DIR:-$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)}"
sweep="$src/tools/sweep"
export SBDEM_BIN SBDEM_MPIRUN

fail() { echo "FAIL: $*" >&2; exit 1; }
work="$PWD/sweep_validate"
rm -rf "$work"
mkdir -p "$work"
cd "$work" || exit 1

write() {  # write NAME.toml with [set] line $2 and the points after it
  local name=$1 set_line=$2
  shift 2
  {
    printf '[sweep]\nname = "%s"\nbase = "%s"\nout = "out_%s"\nranks = 1\njobs = 1\nshare_packing = false\n' \
      "$name" "$src/tests/data/sweep_tiny_cell.toml" "$name"
    printf '[set]\n"time.steps" = 200\n%s\n' "$set_line"
    printf '[[point]]\nname = "good"\n"gravity.g" = 5.0\n'
    printf '%s\n' "$@"
  } >"$name.toml"
}
refused() {  # refused NAME ACTION... : exit 2, nothing written
  local name=$1
  shift
  out=$("$sweep" "$name.toml" "$@" 2>&1)
  rc=$?
  echo "$out"
  [[ $rc -eq 2 ]] || fail "$name $*: exited $rc, expected 2 (refused before running)"
  [[ -e out_$name ]] && fail "$name $*: the output root out_$name was written"
  [[ -e $name.sbatch ]] && fail "$name $*: the Slurm script was written"
  grep -q "no point was run" <<<"$out" || fail "$name $*: the refusal does not say no point was run"
}

# a typo'd key in one point
write typo "" '[[point]]' 'name = "misspelt"' '"gravity.gg" = 10.0'
refused typo --run
grep -q "point misspelt: gravity.gg: unknown key (did you mean gravity.g?) (gravity.gg from \[\[point\]\] #2)" <<<"$out" ||
  fail "the typo is not named with its point, key and place"
grep -q "point good" <<<"$out" && fail "the good point is reported as refused"
refused typo --slurm typo.sbatch
refused typo

# a bad value in one point
write value "" '[[point]]' 'name = "bouncy"' '"material.restitution" = 1.5'
refused value --run
grep -q "point bouncy: material.restitution: must be in (0, 1\] (got 1.5)" <<<"$out" || fail "the bad value is not named"

# a typo in [set]: every point, said once
write set '"materail.stiffness" = 300.0' '[[point]]' 'name = "other"' '"gravity.g" = 7.0'
refused set --run
grep -q "points good, other: materail: unknown section (did you mean material?) (materail.stiffness from \[set\])" <<<"$out" ||
  fail "the [set] typo is not reported once for both points"

# all good: it runs
write fine "" '[[point]]' 'name = "other"' '"gravity.g" = 7.0'
"$sweep" fine.toml --run >fine.log 2>&1 || { cat fine.log; fail "a good sweep did not run"; }
[[ -f out_fine/good/run.json && -f out_fine/other/run.json ]] || fail "the good sweep's points did not run"
ls -a out_fine | grep -q sweep_check && fail "the check's scratch folder was left behind"
echo "sweep_validate: ok"
