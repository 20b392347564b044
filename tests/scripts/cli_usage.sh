#!/usr/bin/env bash
# The command line's outside contract (SPEC section 7): --help succeeds (and lists exit status
# 3), --version succeeds with the version, git describe, compiler, MPI and HDF5 (once, also on
# 2 ranks), and a scene file that does not exist is bad input: exit code 2 and a message that
# names the file.
set -uo pipefail
: "${SBDEM_BIN:?SBDEM_BIN must point at the sbdem executable}"

fail() { echo "FAIL: $*" >&2; exit 1; }

help_out=$("$SBDEM_BIN" --help 2>&1)
rc=$?
[[ $rc -eq 0 ]] || fail "'sbdem --help' exited with $rc, expected 0; output:"$'\n'"$help_out"
[[ -n "$help_out" ]] || fail "'sbdem --help' printed nothing"
grep -q "3 stopped cleanly" <<<"$help_out" || fail "'sbdem --help' does not list exit status 3"

version_out=$("$SBDEM_BIN" --version 2>&1)
rc=$?
[[ $rc -eq 0 ]] || fail "'sbdem --version' exited with $rc, expected 0; output:"$'\n'"$version_out"
grep -Eq '^sbdem [0-9]+\.[0-9]+\.[0-9]+ \(git [^)]+\)$' <<<"$version_out" || fail "no version line: $version_out"
for what in "compiler: " "MPI: " "HDF5: "; do
  grep -q "^$what" <<<"$version_out" || fail "'sbdem --version' lacks '$what': $version_out"
done
if [[ -n "${SBDEM_MPIRUN:-}" ]]; then
  n=$("$SBDEM_MPIRUN" -np 2 "$SBDEM_BIN" --version 2>&1 | grep -c '^sbdem ')
  [[ $n -eq 1 ]] || fail "'sbdem --version' on 2 ranks printed $n version lines"
fi

missing=/nonexistent.toml
run_out=$("$SBDEM_BIN" run "$missing" 2>&1)
rc=$?
[[ $rc -eq 2 ]] || fail "'sbdem run $missing' exited with $rc, expected 2; output:"$'\n'"$run_out"
grep -qF "nonexistent.toml" <<<"$run_out" ||
  fail "'sbdem run $missing' did not name the file; output:"$'\n'"$run_out"

echo "cli_usage: ok"
