#!/usr/bin/env bash
# Issue 18, item 1: no run hangs, and a stop request is honoured in every phase.
#  1. `timeout -s TERM 15 sbdem run inputs/demo.toml --set geometry.sector_degrees=1` (a wedge
#     too narrow to hold a particle layer; it used to loop forever in the fill, ignoring
#     SIGTERM) is refused at once: exit 2 naming geometry.sector_degrees, nothing written.
#  2. A fill that cannot fit (particles.count far above what the lattice holds below the cell's
#     top) is refused by check: exit 2 naming particles.count.
#  3. SIGTERM while a large cell is being filled (the fill polls the stop flag; so does every
#     later loop): the run stops within seconds with a "stopped by SIGTERM" line, exit 4 (stopped
#     cleanly before anything could be continued: not resumable, the same command starts it
#     again; it used to be 3, "resumable", with no checkpoint to resume from).
set -uo pipefail
: "${SBDEM_BIN:?}" "${SBDEM_SOURCE_DIR:?}"
fail() { echo "FAIL: $*" >&2; exit 1; }
scene="$SBDEM_SOURCE_DIR/inputs/demo.toml"
rm -rf x fill big && mkdir -p empty

start=$(date +%s.%N)
out=$(timeout -s TERM -k 5 15 "$SBDEM_BIN" run "$scene" --out x --set geometry.sector_degrees=1 2>&1)
rc=$?
took=$(echo "$(date +%s.%N) - $start" | bc)
[[ $rc -eq 2 ]] || fail "a 1-degree wedge exited $rc (124 or 137: still running 15 s after SIGTERM), expected 2: $out"
grep -q "geometry.sector_degrees" <<<"$out" && grep -q "interaction range" <<<"$out" ||
  fail "the refusal does not name geometry.sector_degrees and the reason: $out"
[[ ! -e x ]] || fail "the refused run wrote x/"
echo "1. sector_degrees=1: exit 2 in $took s: $(grep -o 'geometry.sector_degrees: .\{0,90\}' <<<"$out")"

out=$("$SBDEM_BIN" check "$scene" --set particles.count=2000000 2>&1)
rc=$?
[[ $rc -eq 2 ]] && grep -q "particles.count: .*layers of the loose fill lattice" <<<"$out" ||
  fail "a fill that cannot fit: exit $rc: $out"
echo "2. particles.count=2e6 in the demo cell: exit 2: $(grep -o 'particles.count: .\{0,80\}' <<<"$out")"

# 3. About 6e5 particles take a while to fill (and to list); TERM once the scene is checked.
"$SBDEM_BIN" run "$scene" --out big --set particles.count=600000 --set geometry.fill_height=2.5 \
  --set time.steps=10 --set output.snapshot_interval=0 >big.log 2>&1 &
pid=$!
for _ in $(seq 300); do grep -q "warning" big.log && break; sleep 0.02; done
sleep 0.2
kill -TERM "$pid"
start=$(date +%s.%N)
for _ in $(seq 200); do kill -0 "$pid" 2>/dev/null || break; sleep 0.05; done
kill -0 "$pid" 2>/dev/null && { kill -9 "$pid"; fail "still running 10 s after SIGTERM"; }
wait "$pid"
rc=$?
took=$(echo "$(date +%s.%N) - $start" | bc)
[[ $rc -eq 4 ]] || fail "SIGTERM during the start of a large run: exit $rc (expected 4): $(tail -3 big.log)"
grep -q "stopped by SIGTERM" big.log || fail "no stop line: $(tail -3 big.log)"
grep -q "not resumable" big.log || fail "the stop line does not say it cannot be resumed"
[[ -e big/checkpoint.h5 ]] && fail "a checkpoint after a stop in the fill"
echo "3. SIGTERM while starting 6e5 particles: exit 4 after $took s: $(grep -o 'stopped by SIGTERM[^:;]*' big.log)"
echo "stop_prompt: ok"
