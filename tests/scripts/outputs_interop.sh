#!/usr/bin/env bash
# The outputs in the tools users already have (issue 17), on short runs of the tiny cell
# (tests/data/sweep_tiny_cell.toml: fill, settle, glue, shear with averaging):
#   1. run A (2 ranks, 1000 shear steps) and the same run B uninterrupted to 2000 steps;
#      A continued to 2000 steps on 3 ranks (--restart): its particles.h5 is one series;
#   2. fields.h5 / fields.xdmf of B: tests/python/check_fields_h5.py (h5py always; xarray with
#      h5netcdf and netcdf4, and ParaView's pvpython, where installed);
#   3. particles.h5 of A (continued) against B: tests/python/check_particles_h5.py (h5py;
#      MDAnalysis where installed); ParaView's XDMF readers on A's one series
#      (tools/paraview_check --no-render, which skips without pvpython);
#   4. run.json of B and sbdem --version: tests/python/check_run_json.py.
# Optional tools missing are skipped with a message; the test passes on what could run.
set -uo pipefail
: "${SBDEM_BIN:?}" "${SBDEM_MPIRUN:?}" "${SBDEM_SOURCE_DIR:?}"
py=/usr/bin/python3
src=$SBDEM_SOURCE_DIR
fail() { echo "FAIL: $*" >&2; exit 1; }
work="$PWD/outputs_interop"
rm -rf "$work"
mkdir -p "$work"
cd "$work" || exit 1
cell="$src/tests/data/sweep_tiny_cell.toml"

b_args=(run "$cell" --out B --set time.steps=2000 --quiet)
"$SBDEM_MPIRUN" -np 2 "$SBDEM_BIN" run "$cell" --out A --set time.steps=1000 --quiet >a.log 2>&1 ||
  { cat a.log; fail "run A"; }
"$SBDEM_MPIRUN" -np 2 "$SBDEM_BIN" "${b_args[@]}" >b.log 2>&1 || { cat b.log; fail "run B"; }
"$SBDEM_MPIRUN" -np 3 "$SBDEM_BIN" run "$cell" --restart A/checkpoint.h5 --set time.steps=2000 --quiet \
  >a2.log 2>&1 || { cat a2.log; fail "A continued"; }
ls A/particles_restart_* >/dev/null 2>&1 && fail "A's continuation wrote particles_restart_*.h5"

"$py" "$src/tests/python/check_fields_h5.py" B || fail "fields.h5 / fields.xdmf"
"$py" -W ignore "$src/tests/python/check_particles_h5.py" A B || fail "particles.h5"
"$py" "$src/tools/paraview_check" --no-render A >pv.log 2>&1 || { cat pv.log; fail "ParaView on A's series"; }
grep -E "skipped|passed" pv.log | tail -1
"$py" "$src/tests/python/check_run_json.py" B "$SBDEM_BIN" "$SBDEM_BIN" "${b_args[@]}" || fail "run.json"
echo "outputs_interop: ok"
