#!/usr/bin/python3
"""tools/profile.py's erf fit of the surface band (issue 31): on a synthetic /surface profile
(tests/python/synthetic.py) of known R_c and W, a fine profile is fitted, recovers them and is
marked reliable; a profile of 4 coarse bins (2 degrees of freedom, at most 1-2 bins inside the
band), or a band narrower than the bin spacing, is flagged: a WARNING on stderr, "NOT RELIABLE"
in the line printed, "fit_reliable": false with the reason in profile.json.

Run: /usr/bin/python3 tests/python/test_profile.py (or tests/scripts/tools_python.sh)
"""
import json
import subprocess
import sys
import tempfile
import unittest
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
sys.path.insert(0, str(HERE))
import synthetic  # noqa: E402

D = 2.2e-3


def profile(run):
    p = subprocess.run(["/usr/bin/python3", str(ROOT / "tools" / "profile.py"), str(run)], capture_output=True,
                       text=True, timeout=120)
    js = run / "profile.json"
    return p, (json.loads(js.read_text()) if js.exists() else None)


class BandFit(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory()
        self.dir = Path(self.tmp.name)

    def tearDown(self):
        self.tmp.cleanup()

    def run_with(self, name, **kw):
        synthetic.write_run(self.dir / name, with_surface=True, seed=5, **kw)
        return profile(self.dir / name)

    def test_fine_profile_is_reliable(self):
        p, j = self.run_with("fine")  # bins of dr/4 = 0.55 mm, W = 5 mm
        self.assertEqual(p.returncode, 0, p.stderr)
        self.assertNotIn("WARNING", p.stderr)
        self.assertTrue(j["fit_reliable"])
        self.assertIsNone(j["fit_warning"])
        self.assertGreaterEqual(j["band_bins"], 4)
        w_true, rc_true = 1.2 * D + 0.15 * 0.016, 0.040 - 0.6 * 0.016
        self.assertLess(abs(j["W_m"] - w_true), 4 * j["W_stderr_m"] + 1e-5)
        self.assertLess(abs(j["R_c_m"] - rc_true), 4 * j["R_c_stderr_m"] + 1e-5)

    def test_four_coarse_bins_are_flagged(self):
        p, j = self.run_with("coarse", surface_dr=0.0105)  # 4 bins over the 42 mm annulus
        self.assertEqual(j["surface_bins"], 4)
        self.assertIn("WARNING", p.stderr)
        self.assertIn("not reliable", p.stderr)
        self.assertIn("NOT RELIABLE", p.stdout)
        self.assertFalse(j["fit_reliable"])
        self.assertEqual(j["degrees_of_freedom"], 2)
        self.assertIn("degree(s) of freedom", j["fit_warning"])

    def test_band_narrower_than_the_bins_is_flagged(self):
        p, j = self.run_with("narrow", surface_width=0.4e-3, surface_dr=1.0e-3)  # 42 bins, W < spacing
        self.assertGreaterEqual(j["degrees_of_freedom"], 4)
        self.assertFalse(j["fit_reliable"], j)
        self.assertIn("inside the band", j["fit_warning"])
        self.assertIn("WARNING", p.stderr)


if __name__ == "__main__":
    unittest.main(verbosity=2)
