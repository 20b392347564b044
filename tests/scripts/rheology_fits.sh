#!/usr/bin/env bash
# The analysis tools: tests/python/test_fits.py (every law of SPEC section 6 recovers known
# parameters from synthetic data within its stated uncertainty; the errors cover the truth
# about 68 % of the time; impossible fits are reported, never raised) and
# tests/python/test_rheology_e2e.py (tools/rheology.py on synthetic fields.h5 run directories
# writes report.md, bins.csv, fits.json and every plot). Python: Debian's /usr/bin/python3.
set -uo pipefail
src="${SBDEM_SOURCE_DIR:-$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)}"
py=/usr/bin/python3
"$py" -c "import numpy, scipy, h5py, matplotlib" 2>/dev/null ||
  { echo "FAIL: $py lacks numpy/scipy/h5py/matplotlib (apt-get install python3-numpy python3-scipy python3-h5py python3-matplotlib)" >&2; exit 1; }
export MPLBACKEND=Agg
status=0
for t in test_fits.py test_rheology_e2e.py; do
  echo "== $t"
  "$py" "$src/tests/python/$t" || { echo "FAIL: $t" >&2; status=1; }
done
[[ $status -eq 0 ]] && echo "rheology_fits: ok"
exit $status
