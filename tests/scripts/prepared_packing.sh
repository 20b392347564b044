#!/usr/bin/env bash
# Prepared packings: run A settles and glues a split-bottom cell and writes prepared.h5;
# run B (--set preparation.packing=A/prepared.h5, on 2 ranks) skips fill and settle, and its
# first snapshot is A's packing, byte for byte, particle by particle (positions, velocities,
# radii); with the same physics B is then A's shear phase, bit for bit (same final
# /@state_checksum). Run C changes g: it re-settles first (run.json protocol.resettle) from
# the same packing. run.json reports protocol.packing_source. A packing that does not exist
# or does not fit the cell is bad input (exit 2, naming preparation.packing).
set -uo pipefail
: "${SBDEM_BIN:?}" "${SBDEM_MPIRUN:?}"
fail() { echo "FAIL: $*" >&2; exit 1; }
command -v h5dump >/dev/null || fail "h5dump not found (Debian package hdf5-tools)"
attr() { h5dump -a "$2" "$1" | awk '/\(0\)/{print $2}'; }

rm -rf A B C D && { cat "${SBDEM_SOURCE_DIR:-$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)}/tests/data/plumbing_cell.toml"
  printf '[time]\nsteps = 300\n'; } > cell.toml

"$SBDEM_BIN" run cell.toml --out A --quiet || fail "run A failed"
[[ -f A/prepared.h5 ]] || fail "run A wrote no prepared.h5"
[[ "$(attr A/prepared.h5 /run/phase)" == '"prepared"' ]] || fail "A/prepared.h5 is not of phase prepared"
n=$(attr A/prepared.h5 /run/n_particles)

# The first snapshot of a run from the packing against the packing, by id (rows are ids).
same_as_packing() {  # same_as_packing RUN_DIR
  for h5 in position velocity radius; do
    local ck=$h5
    local start="0,0,0" count="1,$n,3"
    [[ $h5 == radius ]] && start="0,0" count="1,$n"
    h5dump -d "/particles/$ck" -b LE -o "packing_$ck.bin" A/prepared.h5 >/dev/null
    h5dump -d "/particles/all/$h5/value" -s "$start" -c "$count" -b LE \
      -o "$1_$h5.bin" "$1/particles.h5" >/dev/null
    cmp -s "packing_$ck.bin" "$1_$h5.bin" || fail "$1: first snapshot's $h5 differs from A/prepared.h5"
  done
  [[ "$(h5dump -d /particles/all/position/step -s 0 -c 1 "$1/particles.h5" | awk '/\(0\)/{print $2}')" == \
     "$(attr A/prepared.h5 /run/step)" ]] || fail "$1 does not start at the packing's step"
}

"$SBDEM_MPIRUN" -np 2 "$SBDEM_BIN" run cell.toml --out B --quiet --set preparation.packing=A/prepared.h5 ||
  fail "run B from the packing failed"
same_as_packing B
[[ "$(attr B/checkpoint.h5 /state_checksum)" == "$(attr A/checkpoint.h5 /state_checksum)" ]] ||
  fail "B (same physics, from A's packing) did not end bitwise equal to A"
# (A's short settle did not converge: the source says so after the name.)
grep -q '"packing_source": "A/prepared.h5 (its bed was not settled' B/run.json ||
  fail "B/run.json lacks protocol.packing_source (or hides that A's bed did not settle)"
[[ ! -e B/prepared.h5 ]] || fail "B wrote a prepared.h5 without preparing anything"

"$SBDEM_BIN" run cell.toml --out C --quiet --set preparation.packing=A/prepared.h5 --set gravity.g=5.0 ||
  fail "run C (other g) failed"
same_as_packing C
grep -q '"resettle"' C/run.json || fail "C/run.json: no resettle block although g changed"
[[ -f C/prepared.h5 ]] || fail "C did not write its re-settled packing"

for bad in "preparation.packing=missing.h5" "preparation.packing=A/checkpoint.h5"; do
  out=$("$SBDEM_BIN" run cell.toml --out D --quiet --set "$bad" 2>&1)
  rc=$?
  [[ $rc -eq 2 ]] || fail "--set $bad exited $rc, expected 2: $out"
  grep -q "preparation.packing" <<<"$out" || fail "--set $bad: message does not name the key: $out"
  [[ ! -e D ]] || fail "--set $bad wrote D/"
done
out=$("$SBDEM_BIN" run cell.toml --out D --quiet --set preparation.packing=A/prepared.h5 --set geometry.r_outer=0.05 2>&1)
[[ $? -eq 2 ]] && grep -q "geometry.r_outer" <<<"$out" || fail "a packing of another cell was not refused: $out"
echo "prepared_packing: ok"
