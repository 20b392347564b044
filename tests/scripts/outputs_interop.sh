#!/usr/bin/env bash
# The outputs in the tools users already have (issue 17), on one short run of the tiny cell
# (tests/data/sweep_tiny_cell.toml: fill, settle, glue, shear with averaging; 2 ranks):
#   fields.h5 / fields.xdmf: tests/python/check_fields_h5.py (h5py always; xarray with h5netcdf
#   and netcdf4, and ParaView's pvpython, where installed, else "skipped").
# Optional tools missing are skipped with a message; the test passes on what could run.
set -uo pipefail
: "${SBDEM_BIN:?}" "${SBDEM_MPIRUN:?}" "${SBDEM_SOURCE_DIR:?}"
py=/usr/bin/python3
fail() { echo "FAIL: $*" >&2; exit 1; }
work="$PWD/outputs_interop"
rm -rf "$work"
mkdir -p "$work"
cd "$work" || exit 1

"$SBDEM_MPIRUN" -np 2 "$SBDEM_BIN" run "$SBDEM_SOURCE_DIR/tests/data/sweep_tiny_cell.toml" --out run \
  --set time.steps=3000 --quiet >run.log 2>&1 || { cat run.log; fail "the tiny cell did not run"; }
"$py" "$SBDEM_SOURCE_DIR/tests/python/check_fields_h5.py" run || fail "fields.h5 / fields.xdmf"
echo "outputs_interop: ok"
