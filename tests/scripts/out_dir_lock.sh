#!/usr/bin/env bash
# Issue 18, item 4: one run per output directory. Run A holds out/; run B started into it
# 1.5 s later (with another fill height; it used to run too, mixing both runs' files) is
# refused with exit 2 naming A's host and pid, and so is B with --overwrite. After A is
# killed with SIGKILL the kernel has released the lock: run C into the same directory
# (--overwrite) starts and ends normally.
set -uo pipefail
: "${SBDEM_BIN:?}" "${SBDEM_SOURCE_DIR:?}"
fail() { echo "FAIL: $*" >&2; exit 1; }
scene="$SBDEM_SOURCE_DIR/inputs/demo.toml"
rm -rf out

"$SBDEM_BIN" run "$scene" --out out --quiet --set output.snapshot_interval=0 >a.log 2>&1 &
a=$!
for _ in $(seq 200); do [[ -s out/.sbdem.lock ]] && break; sleep 0.05; done
sleep 1.5
kill -0 $a 2>/dev/null || fail "run A ended early: $(tail -2 a.log)"
for extra in "" --overwrite; do
  out=$("$SBDEM_BIN" run "$scene" --out out --quiet --set geometry.fill_height=0.012 $extra 2>&1)
  rc=$?
  [[ $rc -eq 2 ]] || { kill -9 $a; fail "second run $extra exited $rc, expected 2: $out"; }
  grep -q "in use by another sbdem run (host $(hostname) pid $a " <<<"$out" ||
    { kill -9 $a; fail "the refusal does not name A's host and pid $a: $out"; }
done
echo "B refused: $(grep -o 'in use by another.\{0,60\}' <<<"$out")"
kill -9 $a
wait $a 2>/dev/null
"$SBDEM_BIN" run "$scene" --out out --quiet --overwrite --set preparation.settle_max=0.005 \
  --set preparation.allow_unsettled=true --set time.steps=10 >c.log 2>&1 ||
  fail "run C after A was killed: $(tail -2 c.log)"
grep -q '"completed": true' out/run.json || fail "run C did not complete"
echo "C ran after A's SIGKILL (the kernel released the lock)"
echo "out_dir_lock: ok"
