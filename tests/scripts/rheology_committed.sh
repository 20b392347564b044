#!/usr/bin/env bash
# tools/rheology.py on the committed study data (issue 27): tests/python/test_rheology_committed.py
# (validation/paper_sweep: the points committed so far analysed, rate rows in mu(I) only,
# quasi-static rows at 10 Omega/2pi, the study's law names, the same report twice; a committed
# partial report reproduced; validation/laptop: its reports are what --from-bins makes of
# band_bins.csv, the fast rows dilute). Python: Debian's /usr/bin/python3.
set -uo pipefail
src="${SBDEM_SOURCE_DIR:-$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)}"
py=/usr/bin/python3
"$py" -c "import numpy, scipy, h5py, matplotlib" 2>/dev/null ||
  { echo "FAIL: $py lacks numpy/scipy/h5py/matplotlib" >&2; exit 1; }
export MPLBACKEND=Agg
"$py" "$src/tests/python/test_rheology_committed.py" || { echo "FAIL: test_rheology_committed.py" >&2; exit 1; }
echo "rheology_committed: ok"
