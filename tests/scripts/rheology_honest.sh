#!/usr/bin/env bash
# tools/rheology.py's honesty rules of issue 27 on synthetic runs (tests/python/test_rheology_honest.py):
# the quasi-static and rate sets, dilute runs left out of the laws, a valid bin alone in its row
# blank and unused, laws not constrained not drawn, the same report twice, --from-bins.
# Python: Debian's /usr/bin/python3.
set -uo pipefail
src="${SBDEM_SOURCE_DIR:-$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)}"
py=/usr/bin/python3
"$py" -c "import numpy, scipy, h5py, matplotlib" 2>/dev/null ||
  { echo "FAIL: $py lacks numpy/scipy/h5py/matplotlib" >&2; exit 1; }
export MPLBACKEND=Agg
"$py" "$src/tests/python/test_rheology_honest.py" || { echo "FAIL: test_rheology_honest.py" >&2; exit 1; }
echo "rheology_honest: ok"
