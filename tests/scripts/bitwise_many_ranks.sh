#!/usr/bin/env bash
# The same bits on many ranks (issue 30: "8 and 16 oversubscribed ranks give the same bits as
# 1"), beyond the 1-4 ranks of tests/mpi_bitwise: a full ring of the small cell (360 degrees,
# 6 mm of fill, about 2,700 particles, turning at 2 rev/s so that particles cross sector
# boundaries) through fill, 8 ms of frictionless settle, glue and 300 frictional shear steps
# (oversubscribed ranks cost ~50 ms a step on 2 busy cores: the run is kept short).
#  1. 1 rank, 16 ranks in sectors (22.5 degrees each, oversubscribed on any laptop) and
#     8 ranks with METIS parts end with the same checkpoint state_checksum (every particle's
#     state and every spring, an order-free hash).
#  2. 8 ranks stopped at their first stop poll (wall limit 1 ms), continued on 3 ranks from
#     that checkpoint: the same state_checksum again, at the same step.
set -uo pipefail
: "${SBDEM_BIN:?}" "${SBDEM_MPIRUN:?}"
src="${SBDEM_SOURCE_DIR:-$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)}"
py=/usr/bin/python3
fail() { echo "FAIL: $*" >&2; exit 1; }
rm -rf np* ring.toml
{ cat "$src/tests/data/plumbing_cell.toml"; printf '[time]\nsteps = 300\n'; } |
  sed 's/^sector_degrees = 90.0/sector_degrees = 360.0/; s/^fill_height = 0.012/fill_height = 0.006/;
       s/^rotation_hz = 0.1/rotation_hz = 2.0/; s/^settle_max = 0.02/settle_max = 0.008/' >ring.toml
grep -q '^sector_degrees = 360.0' ring.toml && grep -q '^rotation_hz = 2.0' ring.toml &&
  grep -q '^settle_max = 0.008' ring.toml ||
  fail "tests/data/plumbing_cell.toml changed: the ring could not be made from it"

checksum() {  # checksum DIR: the checkpoint's state_checksum and step
  "$py" -c "import h5py,sys; f=h5py.File(sys.argv[1]+'/checkpoint.h5','r'); \
print(int(f.attrs['state_checksum']), int(f['run'].attrs['step']))" "$1"
}
run() {  # run NRANKS DIR [ARGS...]: exit status in $rc
  local np=$1 dir=$2
  shift 2
  SECONDS=0
  "$SBDEM_MPIRUN" -np "$np" "$SBDEM_BIN" run ring.toml --out "$dir" "$@" >"$dir.log" 2>&1
  rc=$?
  echo "   $dir: $np rank(s), exit $rc, $SECONDS s"
}

run 1 np1 || true
((rc == 0)) || { tail "np1.log"; fail "1 rank exited $rc"; }
want=$(checksum np1)
echo "1 rank: state_checksum, step = $want"
run 16 np16
((rc == 0)) || { tail "np16.log"; fail "16 ranks exited $rc"; }
grep -q "decomposition sectors on 16 ranks" np16.log || fail "16 ranks did not run in 16 sectors"
[[ $(checksum np16) == "$want" ]] || fail "16 ranks (sectors): $(checksum np16), 1 rank: $want"
run 8 np8 --set parallel.decomposition=metis
((rc == 0)) || { tail "np8.log"; fail "8 ranks (METIS) exited $rc"; }
[[ $(checksum np8) == "$want" ]] || fail "8 ranks (METIS): $(checksum np8), 1 rank: $want"
echo "1. 16 ranks (sectors) and 8 ranks (METIS): the same state_checksum"

run 8 np8cut --set parallel.decomposition=metis --set output.wall_limit=0.001
((rc == 3)) || { tail "np8cut.log"; fail "8 ranks with a 1 ms wall limit exited $rc, not 3"; }
cut_step=$(checksum np8cut | cut -d' ' -f2)
run 3 np8cut --restart np8cut/checkpoint.h5
((rc == 0)) || { tail "np8cut.log"; fail "the restart on 3 ranks exited $rc"; }
[[ $(checksum np8cut) == "$want" ]] ||
  fail "stopped on 8 ranks at step $cut_step, continued on 3: $(checksum np8cut), 1 rank: $want"
echo "2. stopped on 8 ranks at step $cut_step, continued on 3: the same state_checksum"
echo "bitwise_many_ranks: ok"
