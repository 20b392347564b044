#!/usr/bin/env bash
# Issue 29: log.txt in the run directory, one log across a restart, and the progress interval.
#  1. A 2-rank run stopped at its wall limit (exit 3): log.txt opens with the header (version,
#     command line, ranks, the derived numbers of `sbdem info`), then holds every line the
#     terminal showed (warnings, decomposition, progress lines, the stop), in that order.
#  2. Its --restart appends to the same log.txt after a marker line naming the checkpoint and
#     its step; the log ends with "done"; run.json lists log.txt.
#  3. output.progress_interval = 0 gives a progress line at every check (every 50 steps: as
#     many lines as checks); a negative one is refused naming the key (exit 2, nothing run).
set -uo pipefail
: "${SBDEM_BIN:?}" "${SBDEM_MPIRUN:?}"
fail() { echo "FAIL: $*" >&2; exit 1; }
rm -rf a bad && { cat "${SBDEM_SOURCE_DIR:-$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)}/tests/data/plumbing_cell.toml"
  printf '[time]\nsteps = 400\n'; } > cell.toml

# A wall limit of 1 ms: shorter than any machine's first steps, so the stop never races the end.
"$SBDEM_MPIRUN" -np 2 "$SBDEM_BIN" run cell.toml --out a --set output.progress_interval=0 \
  --set output.wall_limit=0.001 >term1.out 2>term1.err
rc=$?
[[ $rc -eq 3 ]] || { cat term1.err; fail "the first part exited $rc, not 3 (stopped at the wall limit)"; }
[[ -s a/log.txt ]] || fail "no a/log.txt"
head -1 a/log.txt | grep -q "^==== sbdem run, started " || fail "log.txt does not open with the run marker: $(head -1 a/log.txt)"
for w in "^version          sbdem " "^command line     .*sbdem run cell.toml --out a" "^ranks            2 on " \
         "^time step        dt " "^contact time     t_c "; do
  grep -q "$w" a/log.txt || fail "log.txt header lacks '$w'"
done
grep -q "stopped at the wall limit" a/log.txt || fail "the stop is not in log.txt"
n_progress=$(grep -c "^\[s[a-z]*\] step " a/log.txt)

"$SBDEM_MPIRUN" -np 2 "$SBDEM_BIN" run cell.toml --restart a/checkpoint.h5 --set output.progress_interval=0 \
  >term2.out 2>term2.err || { cat term2.err; fail "the restart failed"; }
step=$(/usr/bin/python3 -c "import h5py; print(int(h5py.File('a/checkpoint.h5','r')['run'].attrs['step']))" 2>/dev/null || true)
# Every line sbdem showed on the terminal (stdout and stderr; mpirun adds its own about the
# exit status 3) is in the log, in the terminal's order, those of the restart after its marker
# (its first lines, the notes on the keys that differ from the checkpoint's run, came before
# the log was open).
/usr/bin/python3 - a/log.txt <<'PY' || fail "log.txt does not hold what the terminal showed"
import sys
log = open(sys.argv[1]).read().splitlines()
restart = next(i for i, l in enumerate(log) if l.startswith("==== sbdem restart"))
parts = {"term1": log[:restart], "term2": log[restart:]}
n = 0
for run, part in parts.items():
    for stream in ("out", "err"):
        lines = [l for l in open(f"{run}.{stream}").read().splitlines() if l.startswith(("sbdem", "["))]
        assert lines or (run, stream) == ("term1", "err"), f"{run}.{stream}: no line of sbdem's"
        at = 0
        for l in lines:
            assert l in part[at:], f"{run}.{stream}: {l!r} not in its part of log.txt (after line {at})"
            at = part.index(l, at) + 1
            n += 1
print(f"   the {n} lines sbdem showed on the terminals are in log.txt, in order")
PY
grep -q "warning: .*output.wall_limit is 0.0 here but was 0.001" a/log.txt || fail "the restart's note is not in log.txt"
[[ $(grep -c "^==== sbdem run, started " a/log.txt) -eq 1 ]] || fail "the restart replaced or repeated the run marker"
grep -q "^==== sbdem restart, started .*: continues a/checkpoint.h5 at step [0-9]* (t = .* s, phase " a/log.txt ||
  fail "no restart marker in log.txt: $(grep '^====' a/log.txt)"
[[ $(grep -c "^version " a/log.txt) -eq 2 ]] || fail "the restart did not write its header"
tail -1 a/log.txt | grep -q "^sbdem: done: " || fail "log.txt does not end with done: $(tail -1 a/log.txt)"
[[ $(grep -c "^\[s[a-z]*\] step " a/log.txt) -gt $n_progress ]] || fail "the restart's progress lines are not in log.txt"
grep -q '"log": "log.txt"' a/run.json || fail "run.json files do not list log.txt"
echo "1-2. log.txt: $(wc -l <a/log.txt) lines, $(grep -c '^\[s[a-z]*\] step ' a/log.txt) progress lines, markers:"
grep "^====" a/log.txt

# 3. progress_interval = 0: a line at every check of the restarted part (one every 50 steps).
first=$(grep -A1000 "^==== sbdem restart" a/log.txt | grep -m1 -o "^\[[a-z]*\] step [0-9]*" | grep -o "[0-9]*$")
last=$(grep -o "^\[[a-z]*\] step [0-9]*" a/log.txt | tail -1 | grep -o "[0-9]*$")
n_after=$(grep -A1000 "^==== sbdem restart" a/log.txt | grep -c "^\[s[a-z]*\] step ")
[[ $n_after -eq $(( (last - first) / 50 + 1 )) ]] ||
  fail "progress_interval = 0: $n_after lines from step $first to $last, not one every 50 steps"
out=$("$SBDEM_BIN" run cell.toml --out bad --set output.progress_interval=-1 2>&1)
rc=$?
[[ $rc -eq 2 && ! -e bad ]] || fail "a negative progress_interval: exit $rc (want 2, nothing written): $out"
grep -q "output.progress_interval" <<<"$out" || fail "the refusal does not name the key: $out"
echo "3. progress_interval = 0: $n_after lines for steps $first..$last; -1 refused: $out"
echo "run_log: ok"
