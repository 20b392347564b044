#!/usr/bin/python3
"""tools/rheology.py on the committed study data (issue 27):

- validation/paper_sweep (the points of inputs/sweeps/paper_budget.toml committed so far, one
  by one as they finish): the tool runs, the rate rows (rate_*) feed mu(I) only, the
  quasi-static rows are selected at gammadot_c = 10 Omega/2pi, every law of fits.json is named as
  the study names it, and the report made twice from the same files is the same (fits.json,
  bins.csv byte for byte). The committed report (report/) is what the tool makes of the points it
  lists (a point committed after it, such as the last one still running, does not change it).
- validation/laptop: its reports are what `--from-bins validation/laptop/band_bins.csv` makes
  (the committed input: the runs' fields.h5 are not committed), the fast rows are dilute and out
  of the law fits, no fabric norm is negative.

Run: /usr/bin/python3 tests/python/test_rheology_committed.py (or tests/scripts/rheology_committed.sh)
"""
import json
import os
import subprocess
import tempfile
import unittest
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
RHEOLOGY = ROOT / "tools" / "rheology.py"
SWEEP = ROOT / "validation" / "paper_sweep"
LAPTOP = ROOT / "validation" / "laptop"
STUDY_NAMES = ["kappa_law.mu_r", "kappa_law.kappa_0", "kappa_law.alpha", "local_mu.mu_r", "local_mu.p_star_sigma",
               "local_mu.beta1", "packing.nu_c", "packing.a_star", "fabric.F_r", "fabric.p_star_F", "fabric.beta2",
               "fabric_correlation.b", "fabric_correlation.mu_iso", "rate.mu_0", "rate.mu_2", "rate.I_0"]


def rheology(*args):
    return subprocess.run(["/usr/bin/python3", str(RHEOLOGY), *map(str, args)], capture_output=True, text=True,
                          timeout=900, cwd=ROOT)


def points(root):
    return sorted(d.name for d in root.iterdir() if (d / "fields.h5").is_file())


def assert_same_parameters(test, a, b, what):
    """The flat parameters of two fits.json agree: constrained ones to a thousandth of their
    error (another numpy or scipy may move the last digits), the flags exactly."""
    test.assertEqual(sorted(a), sorted(b), what)
    for k, v in a.items():
        w = b[k]
        test.assertEqual(v["constrained"], w["constrained"], f"{what}: {k}")
        if v["constrained"] and v["value"] is not None:
            test.assertAlmostEqual(v["value"], w["value"], delta=1e-3 * v["error"] + 1e-12, msg=f"{what}: {k}")


@unittest.skipUnless(SWEEP.is_dir() and points(SWEEP), "no committed paper_sweep point")
class PaperSweep(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory()
        cls.out = [Path(cls.tmp.name) / f"r{i}" for i in (1, 2)]
        cls.procs = [rheology(os.path.relpath(SWEEP, ROOT), "--out", o) for o in cls.out]
        cls.fj = json.loads((cls.out[0] / "fits.json").read_text()) if cls.procs[0].returncode == 0 else None

    @classmethod
    def tearDownClass(cls):
        cls.tmp.cleanup()

    def test_runs_and_is_deterministic(self):
        for p in self.procs:
            self.assertEqual(p.returncode, 0, p.stdout + p.stderr)
        for name in ("fits.json", "bins.csv"):
            self.assertEqual((self.out[0] / name).read_bytes(), (self.out[1] / name).read_bytes(), name)
        self.assertEqual(sorted(self.fj["runs"]), points(SWEEP))

    def test_rate_rows_for_mu_of_I_only(self):
        for name, r in self.fj["runs"].items():
            if name.startswith("rate_"):
                self.assertFalse(r["quasistatic_set"], name)
            if r["quasistatic_set"]:
                self.assertAlmostEqual(r["gammadot_c"], 10 * r["rotation_hz"], msg=name)
                self.assertFalse(r["dilute"], name)
        qs = [n for n, r in self.fj["runs"].items() if r["quasistatic_set"]]
        self.assertTrue(qs, "no quasi-static row")
        # the pooled quasi-static laws use the quasi-static rows' bins, and those only
        # (bins whose error sbdem did not state are counted where a fit leaves them out)
        packing = self.fj["laws"]["packing"]
        self.assertEqual(packing["n_points"] + packing.get("left_out_error_not_stated", 0),
                         sum(self.fj["runs"][n]["bins"] for n in qs))

    def test_laws_named(self):
        for n in STUDY_NAMES:
            self.assertIn(n, self.fj["parameters"])
            self.assertIsInstance(self.fj["parameters"][n]["constrained"], bool)
        for law in self.fj["laws"].values():
            if law["done"]:
                self.assertTrue(law["error_bars"])
                self.assertIn("chi2_red", law)

    @unittest.skipUnless((SWEEP / "report" / "fits.json").is_file(), "no report committed")
    def test_report_reproduces(self):
        """The committed report is what the tool makes of the points it holds."""
        committed = json.loads((SWEEP / "report" / "fits.json").read_text())
        held = sorted(committed["runs"])
        with tempfile.TemporaryDirectory() as t:
            sub = Path(t) / "paper_sweep"
            sub.mkdir()
            for n in held:
                (sub / n).symlink_to(SWEEP / n)
            p = rheology(sub, "--out", Path(t) / "r")
            self.assertEqual(p.returncode, 0, p.stderr)
            fresh = json.loads((Path(t) / "r" / "fits.json").read_text())
        assert_same_parameters(self, committed["parameters"], fresh["parameters"], "paper_sweep/report")


@unittest.skipUnless((LAPTOP / "band_bins.csv").is_file(), "no laptop band_bins.csv")
class Laptop(unittest.TestCase):
    def test_reports_reproduce_and_fast_rows_are_dilute(self):
        with tempfile.TemporaryDirectory() as t:
            for mode in ("quasistatic", "rheology"):
                out = Path(t) / mode
                p = rheology("--from-bins", "validation/laptop/band_bins.csv", "--mode", mode, "--out", out)
                self.assertEqual(p.returncode, 0, p.stdout + p.stderr)
                fresh = json.loads((out / "fits.json").read_text())
                committed = json.loads((LAPTOP / f"report_{mode}" / "fits.json").read_text())
                assert_same_parameters(self, committed["parameters"], fresh["parameters"], f"laptop {mode}")
                runs = fresh["runs"]
                for n in ("g10_kn100_f2", "g10_kn100_f4_spin10"):
                    self.assertTrue(runs[n]["dilute"], n)
                    self.assertFalse(runs[n]["quasistatic_set"] or runs[n]["rheology_set"], n)
                self.assertFalse(any(r["dilute"] for n, r in runs.items() if "_f2" not in n and "_f4" not in n))
                for k in ("fabric.F_r", "rate_fabric.F_0", "rate_fabric.F_2"):
                    v = fresh["parameters"][k]["value"]
                    self.assertTrue(v is None or v >= 0, f"{k} = {v}")
                # the bins alone in their row at the split of the glued bottom are out
                self.assertGreaterEqual(sum(r["bins_isolated"] for r in runs.values()), 16)


if __name__ == "__main__":
    unittest.main(verbosity=2)
