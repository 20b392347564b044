#!/usr/bin/python3
"""The local queue of tools/sweep (sbdem_tools.sweep_queue, issue 29) against a fake sbdem and a
fake launcher, so it needs no build: the points run at most --jobs at once, a point that fails
is reported failed and the queue's status is 1; a second queue runs only what is not done (a
done point is not run again, a failed one only with retry_failed); the Slurm array script of
the same sweep has one task per point and runs tools/sweep --point.

Run: /usr/bin/python3 tests/python/test_sweep_queue.py (or tests/scripts/tools_python.sh)
"""
import io
import os
import stat
import sys
import tempfile
import unittest
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "tools"))

from sbdem_tools import sweep as sw  # noqa: E402
from sbdem_tools.sweep_queue import Queue  # noqa: E402

# A fake sbdem: check and info answer, keys --json is unknown (the sweep falls back to its own
# lists), run writes run.json (failed when the scene's restitution is 0.5) and counts its runs.
FAKE_SBDEM = r'''#!/bin/bash
case "$1" in
  check) echo "$2: ok"; exit 0 ;;
  info) echo "particles        10"; exit 0 ;;
  keys) echo "unknown option" >&2; exit 2 ;;
  run) ;;
  *) exit 2 ;;
esac
scene=$2; out=
while [[ $# -gt 0 ]]; do [[ $1 == --out ]] && out=$2; shift; done
mkdir -p "$out"
echo run >>"$(dirname "$0")/runs.log"
if grep -q "restitution = 0.5" "$scene"; then
  echo '{"failed": "fake failure", "exit_status": 1}' >"$out/run.json"; exit 1
fi
sleep 0.3
echo '{"steps": 10, "parameters": {}, "completed": true}' >"$out/run.json"
'''
# A fake launcher: drops "-np N" and runs the rest.
FAKE_MPIRUN = '#!/bin/bash\n[[ $1 == -np ]] && shift 2\nexec "$@"\n'


def executable(path, text):
    path.write_text(text)
    path.chmod(path.stat().st_mode | stat.S_IXUSR)
    return path


class LocalQueue(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory(prefix="sbdem_queue_")
        d = Path(self.tmp.name)
        self.sbdem = executable(d / "sbdem", FAKE_SBDEM)
        self.mpirun = executable(d / "mpirun", FAKE_MPIRUN)
        self.runs = d / "runs.log"
        (d / "base.toml").write_text('[scene]\nkind = "particles"\n[material]\nrestitution = 0.875\n')
        self.file = d / "s.toml"
        self.file.write_text('[sweep]\nname = "q"\nbase = "base.toml"\nshare_packing = false\n'
                             '[grid]\n"material.restitution" = [0.875, 0.5, 0.9]\n')
        self.out = d / "out"

    def tearDown(self):
        self.tmp.cleanup()

    def sweep(self):
        s = sw.Sweep(self.file, out=self.out, ranks=1, jobs=2, sbdem=self.sbdem, mpirun=str(self.mpirun))
        s.plan_groups()
        s.prepare_dirs()
        return s

    def queue(self, **kw):
        log = io.StringIO()
        rc = Queue(self.sweep(), 2, progress_every=1e9, out=log, **kw).run()
        return rc, log.getvalue()

    def runs_so_far(self):
        return len(self.runs.read_text().splitlines()) if self.runs.exists() else 0

    def test_runs_fails_and_resumes(self):
        rc, log = self.queue()
        self.assertEqual(rc, 1, log)  # one point failed
        self.assertEqual(self.runs_so_far(), 3, log)
        states = {p.name: p for p in self.sweep().points}
        done = [n for n in states if sw.run_complete(self.out / n)]
        failed = [n for n in states if sw.run_failed(self.out / n)]
        self.assertEqual(len(done), 2, log)
        self.assertEqual(len(failed), 1, log)
        self.assertIn("e0.5", failed[0])
        # again: nothing runs (the failed point is left alone), still status 1
        rc, log = self.queue()
        self.assertEqual(rc, 1, log)
        self.assertEqual(self.runs_so_far(), 3, log)
        # with retry_failed: only the failed point runs again
        rc, log = self.queue(retry_failed=True)
        self.assertEqual(self.runs_so_far(), 4, log)

    def test_slurm_array_script(self):
        s = self.sweep()
        script = Path(self.tmp.name) / "job.sbatch"
        sw.slurm_script(s, script, ROOT / "tools" / "sweep")
        text = script.read_text()
        self.assertIn("#SBATCH --array=0-2", text)
        self.assertIn("--point", text)
        self.assertIn(str(ROOT / "tools" / "sweep"), text)


if __name__ == "__main__":
    os.environ.pop("SBDEM_BIN", None)
    unittest.main(verbosity=1)
