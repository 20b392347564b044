#!/usr/bin/env bash
# The Python tools' own unit tests that need no sbdem run (issue 31): the fields.h5 checksum
# reader (tests/python/test_fields_checksum.py), the surface-band fit's bin count (test_profile.py),
# replicas combined by tools/rheology.py and copies refused (test_replicas.py), the package's
# entry points, sbdem_tools.schema on `sbdem keys --json` and the sweep's shareable keys from it
# (test_package.py), the local queue against a fake sbdem and its Slurm array script
# (test_sweep_queue.py, issue 29).
# Python: Debian's /usr/bin/python3 (numpy, scipy, h5py, matplotlib).
set -uo pipefail
src="${SBDEM_SOURCE_DIR:-$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)}"
py=/usr/bin/python3
"$py" -c "import numpy, scipy, h5py, matplotlib" 2>/dev/null ||
  { echo "FAIL: $py lacks numpy/scipy/h5py/matplotlib" >&2; exit 1; }
export MPLBACKEND=Agg
status=0
for t in test_package.py test_sweep_queue.py test_fields_checksum.py test_profile.py test_replicas.py; do
  echo "== $t"
  "$py" "$src/tests/python/$t" || { echo "FAIL: $t" >&2; status=1; }
done
[[ $status -eq 0 ]] && echo "tools_python: ok"
exit $status
