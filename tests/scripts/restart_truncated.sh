#!/usr/bin/env bash
# A bad --restart file is bad input, never a crash: a truncated checkpoint, one with a
# corrupted byte, an empty file, a file that is not a checkpoint and a missing file each make
# `sbdem run --restart` exit 2 with a message naming the file (on 1 rank; the truncated and
# the corrupted one also on 2 ranks, where every rank reads the file), and
# nothing is written into the output directory.
set -uo pipefail
: "${SBDEM_BIN:?}" "${SBDEM_MPIRUN:?}"
fail() { echo "FAIL: $*" >&2; exit 1; }

rm -rf good out && scene="$SBDEM_SOURCE_DIR/inputs/verify_bed.toml"
"$SBDEM_BIN" run "$scene" --out good --quiet --set time.steps=300 --set output.snapshot_interval=0 ||
  fail "could not make a checkpoint"
size=$(stat -c %s good/checkpoint.h5)

head -c $((size / 2)) good/checkpoint.h5 >truncated.h5
head -c 96 good/checkpoint.h5 >stub.h5
: >empty.h5
# One radius (1 mm: bytes fc a9 f1 d2 4d 62 50 3f) of /particles/radius changed in its last bit:
# the file stays readable HDF5, only the checksum can tell.
cp good/checkpoint.h5 corrupt.h5
offset=$(LC_ALL=C grep -obUaP '\xfc\xa9\xf1\xd2\x4d\x62\x50\x3f' corrupt.h5 | head -1 | cut -d: -f1)
[[ -n "$offset" ]] || fail "no radius of 1 mm found in the checkpoint's bytes"
printf '\xfd' | dd of=corrupt.h5 bs=1 seek="$offset" conv=notrunc status=none
cp good/particles.h5 foreign.h5

mkdir -p out && touch out/marker
for f in truncated.h5 stub.h5 empty.h5 corrupt.h5 foreign.h5 missing.h5; do
  nps="1"
  [[ $f == truncated.h5 || $f == corrupt.h5 ]] && nps="1 2"
  for np in $nps; do
    launch=("$SBDEM_BIN")  # one rank: a singleton start, without mpirun
    par=()  # verify_bed sits on the axis: more than one rank needs METIS parts
    [[ $np -gt 1 ]] && launch=("$SBDEM_MPIRUN" -np "$np" "$SBDEM_BIN") && par=(--set 'parallel.decomposition="metis"')
    msg=$("${launch[@]}" run "$scene" --restart "$f" --out out --quiet "${par[@]}" 2>&1)
    rc=$?
    [[ $rc -eq 2 ]] || fail "--restart $f on $np ranks exited $rc, expected 2; output: $msg"
    grep -q "$f" <<<"$msg" || fail "--restart $f on $np ranks: message does not name the file: $msg"
    grep -qiE "segmentation|core dumped|on signal|terminate called" <<<"$msg" && fail "--restart $f: crashed: $msg"
    [[ "$(ls out)" == "marker" ]] || fail "--restart $f wrote into out/: $(ls out)"
  done
  echo "  $f: $(grep -m1 "$f" <<<"$msg")"
done
msg=$("$SBDEM_BIN" run "$scene" --restart corrupt.h5 --out out 2>&1)
grep -q "checksum" <<<"$msg" || fail "the corrupted radius was not caught by the checksum: $msg"
echo "restart_truncated: ok"
