#!/usr/bin/env bash
# The command line's outside contract (SPEC section 7): --help succeeds, and a scene file that
# does not exist is bad input: exit code 2 and a message that names the file.
set -uo pipefail
: "${SBDEM_BIN:?SBDEM_BIN must point at the sbdem executable}"

fail() { echo "FAIL: $*" >&2; exit 1; }

help_out=$("$SBDEM_BIN" --help 2>&1)
rc=$?
[[ $rc -eq 0 ]] || fail "'sbdem --help' exited with $rc, expected 0; output:"$'\n'"$help_out"
[[ -n "$help_out" ]] || fail "'sbdem --help' printed nothing"

missing=/nonexistent.toml
run_out=$("$SBDEM_BIN" run "$missing" 2>&1)
rc=$?
[[ $rc -eq 2 ]] || fail "'sbdem run $missing' exited with $rc, expected 2; output:"$'\n'"$run_out"
grep -qF "nonexistent.toml" <<<"$run_out" ||
  fail "'sbdem run $missing' did not name the file; output:"$'\n'"$run_out"

echo "cli_usage: ok"
