#!/usr/bin/python3
"""tools/rheology.py end to end on synthetic run directories (tests/python/synthetic.py):
two runs -> report.md, bins.csv, fits.json and every plot; the per-run tau = mu_0global p
matches the synthetic data; fits that need more runs are reported as not done, never a crash.
Then a fuller synthetic sweep (the 16 rows of SPEC section 5) -> every across-run law fitted,
the known packing and fabric-friction parameters recovered, fits.json naming them as the study
does (kappa_law.mu_r, packing.nu_c, ...), every figure as PNG and PDF (the honesty rules of
issue 27 are tests/python/test_rheology_honest.py). And broken inputs (a run without
fields.h5, an empty sweep, a fields.h5 without stderr) still give a report.

Run: /usr/bin/python3 tests/python/test_rheology_e2e.py (or tests/scripts/rheology_fits.sh)
"""
import csv
import json
import math
import subprocess
import sys
import tempfile
import unittest

import numpy as np
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
sys.path.insert(0, str(HERE))
import synthetic  # noqa: E402

RHEOLOGY = ROOT / "tools" / "rheology.py"
PLOTS = ["tau_vs_p.png", "mu_vs_kappa.png", "mu_vs_pstar.png", "nu_vs_pstar.png", "fdev_vs_pstar.png",
         "mu_vs_fdev.png", "mu_vs_I.png", "fdev_vs_I.png"]  # the shape factors' plots need those fields
ROWS = [(0.5, 0.005, 100), (1, 0.01, 100), (2, 0.01, 100), (5, 0.01, 100), (5, 0.01, 500), (10, 0.01, 100),
        (10, 0.01, 1000), (10, 0.01, 1e4), (20, 0.01, 100), (20, 0.01, 400), (50, 0.01, 100), (50, 0.01, 1000),
        (10, 0.1, 100), (10, 0.5, 100), (10, 1.0, 100), (10, 2.0, 100)]


def rheology(*args):
    return subprocess.run(["/usr/bin/python3", str(RHEOLOGY), *map(str, args)], capture_output=True, text=True,
                          timeout=300)


def is_png(path):
    with open(path, "rb") as f:
        return f.read(8) == b"\x89PNG\r\n\x1a\n"


class TwoRuns(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory()
        root = Path(cls.tmp.name) / "sweep"
        cls.expected = {}
        cls.expected["g10_kn100_f0.1"] = synthetic.write_run(root / "g10_kn100_f0.1", g=10, k_n=100, rotation_hz=0.1,
                                                             seed=1)
        cls.expected["g20_kn1000_f0.1"] = synthetic.write_run(root / "g20_kn1000_f0.1", g=20, k_n=1000,
                                                              rotation_hz=0.1, seed=2)
        (root / "_prepared").mkdir()  # the sweep's own folders are not runs
        cls.root = root
        cls.out = Path(cls.tmp.name) / "report"
        cls.proc = rheology(root, "--out", cls.out)

    @classmethod
    def tearDownClass(cls):
        cls.tmp.cleanup()

    def test_exit_and_summary(self):
        self.assertEqual(self.proc.returncode, 0, self.proc.stdout + self.proc.stderr)
        self.assertIn("2 run(s), 2 with shear-band bins", self.proc.stdout)

    def test_every_output_written(self):
        for name in ["report.md", "bins.csv", "fits.json"] + PLOTS:
            p = self.out / name
            self.assertTrue(p.is_file() and p.stat().st_size > 0, name)
            if name.endswith(".png"):
                self.assertTrue(is_png(p), name)
        for run in self.expected:
            self.assertTrue(is_png(self.out / "maps" / f"{run}.png"), run)

    def test_report_tables(self):
        text = (self.out / "report.md").read_text()
        for run in self.expected:
            self.assertIn(f"| {run} |", text)
        self.assertIn("±", text)
        # two runs: the kappa law cannot be fitted, and says why
        self.assertRegex(text, r"\| kappa_law \(mu_kappa\) \|.*not done: too few distinct kappa")
        for law in ("mu_pstar", "packing", "fdev_pstar", "mu_fdev", "mu_I", "fdev_I", "mu_log"):
            self.assertIn(f" ({law}) |", text)

    def test_per_run_mu_matches_the_data(self):
        fj = json.loads((self.out / "fits.json").read_text())
        for run, exp in self.expected.items():
            f = fj["runs"][run]["fits"]["origin_line"]
            self.assertTrue(f["ok"])
            v, e = f["parameters"]["mu_0global"]["value"], f["parameters"]["mu_0global"]["error"]
            self.assertGreater(e, 0)
            self.assertLess(abs(v - exp["mu_0global_expected"]), 4 * e + 1e-3,
                            f"{run}: mu_0global {v} +- {e}, data {exp['mu_0global_expected']}")
            self.assertEqual(f["n"], fj["runs"][run]["bins"])

    def test_bins_csv(self):
        with open(self.out / "bins.csv") as fh:
            rows = list(csv.DictReader(fh))
        fj = json.loads((self.out / "fits.json").read_text())
        self.assertEqual(len(rows), sum(r["bins"] for r in fj["runs"].values()))
        for col in ("run", "r_m", "z_m", "p_Pa", "tau_Pa", "mu", "nu", "gammadot_1_s", "I", "p_star", "F_dev",
                    "kappa"):
            self.assertIn(col, rows[0])
        for row in rows:
            gc = float(row["gammadot_c_1_s"])
            self.assertGreater(float(row["gammadot_1_s"]), gc)  # the band selection of SPEC 6
            self.assertAlmostEqual(gc, 10 * float(row["rotation_hz"]))
            self.assertAlmostEqual(float(row["mu"]), float(row["tau_Pa"]) / float(row["p_Pa"]), places=6)

    def test_rheology_mode_lower_threshold(self):
        out = Path(self.tmp.name) / "report_rh"
        p = rheology(self.root, "--out", out, "--mode", "rheology")
        self.assertEqual(p.returncode, 0, p.stdout + p.stderr)
        qs = json.loads((self.out / "fits.json").read_text())
        rh = json.loads((out / "fits.json").read_text())
        for run in self.expected:
            self.assertGreater(rh["runs"][run]["bins"], qs["runs"][run]["bins"])
            self.assertAlmostEqual(rh["runs"][run]["gammadot_c"], 0.1)


class FullSweep(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory()
        root = Path(cls.tmp.name) / "sweep"
        names = []
        for i, (g, f, k) in enumerate(ROWS):
            name = f"g{g:g}_kn{k:g}_f{f:g}"
            synthetic.write_run(root / name, g=g, k_n=k, rotation_hz=f, seed=10 + i)
            names.append(name)
        (root / "sweep.json").write_text(json.dumps({"points": names}))
        cls.out = root / "report_quasistatic"
        cls.proc = rheology(root, "--no-maps")  # default report directory; maps: TwoRuns
        cls.fits = json.loads((cls.out / "fits.json").read_text()) if cls.proc.returncode == 0 else None

    @classmethod
    def tearDownClass(cls):
        cls.tmp.cleanup()

    def test_every_law_fitted(self):
        self.assertEqual(self.proc.returncode, 0, self.proc.stdout + self.proc.stderr)
        for law in ("mu_kappa", "mu_pstar", "packing", "fdev_pstar", "mu_fdev", "mu_I", "fdev_I"):
            self.assertTrue(self.fits["across"][law]["ok"], f"{law}: {self.fits['across'][law]['message']}")
        self.assertEqual(self.fits["across"]["mu_kappa"]["n"], 12)  # the quasi-static rows
        self.assertEqual(len(self.fits["runs"]), 16)

    def test_known_parameters(self):
        law = synthetic.LAW
        a = self.fits["across"]
        for key, name, truth in (("packing", "a*", law["a*"]), ("packing", "nu_c", law["nu_c"]),
                                 ("mu_fdev", "b", law["b"]), ("mu_fdev", "mu_iso", law["mu_iso"]),
                                 ("mu_pstar", "mu_r", law["mu_r"])):
            par = a[key]["parameters"][name]
            # the synthetic friction also has a small inertial part that the laws do not model
            self.assertLess(abs(par["value"] - truth), max(4 * par["error"], 0.03 * abs(truth)),
                            f"{key}.{name}: {par} vs {truth}")

    def test_laws_named_as_the_study(self):
        """fits.json "laws" and "parameters": each law's parameters under the study's names
        (issue 27 item 5) with value, error, constrained, and the fit's chi2_red, n_points and
        error_bars; the values are those of "across"."""
        names = ["kappa_law.mu_r", "kappa_law.kappa_0", "kappa_law.alpha", "local_mu.mu_r", "local_mu.p_star_sigma",
                 "local_mu.beta1", "packing.nu_c", "packing.a_star", "fabric.F_r", "fabric.p_star_F", "fabric.beta2",
                 "fabric_correlation.b", "fabric_correlation.mu_iso", "rate.mu_0", "rate.mu_2", "rate.I_0"]
        flat = self.fits["parameters"]
        for n in names:
            self.assertIn(n, flat)
            for k in ("value", "error", "constrained", "chi2_red", "n_points", "error_bars"):
                self.assertIn(k, flat[n], n)
            self.assertIsInstance(flat[n]["constrained"], bool)
            self.assertTrue(flat[n]["constrained"], f"{n}: {flat[n]}")  # the synthetic sweep fixes every law
        a = self.fits["across"]
        self.assertEqual(flat["packing.a_star"]["value"], a["packing"]["parameters"]["a*"]["value"])
        self.assertEqual(flat["local_mu.p_star_sigma"]["error"], a["mu_pstar"]["parameters"]["p*_sigma"]["error"])
        self.assertEqual(flat["kappa_law.alpha"]["n_points"], 12)
        law = synthetic.LAW
        for n, truth in (("packing.nu_c", law["nu_c"]), ("packing.a_star", law["a*"]),
                         ("fabric_correlation.b", law["b"]), ("kappa_law.mu_r", law["mu_r"])):
            v = flat[n]
            self.assertLess(abs(v["value"] - truth), max(4 * v["error"], 0.03 * abs(truth)), f"{n}: {v} vs {truth}")
        self.assertIn("time error", flat["packing.nu_c"]["error_bars"])
        self.assertTrue(self.fits["laws"]["rate"]["drawn"])

    def test_figures_png_and_pdf(self):
        for name in PLOTS:
            self.assertTrue(is_png(self.out / name), name)
            pdf = (self.out / name).with_suffix(".pdf")
            self.assertTrue(pdf.is_file() and pdf.read_bytes()[:5] == b"%PDF-", pdf)

    def test_rheology_set_is_the_rate_rows(self):
        rh = sorted(k for k, r in self.fits["runs"].items() if r["rheology_set"])
        self.assertEqual(rh, sorted(["g10_kn100_f0.01", "g10_kn100_f0.1", "g10_kn100_f0.5", "g10_kn100_f1",
                                     "g10_kn100_f2"]))
        qs = [k for k, r in self.fits["runs"].items() if r["quasistatic_set"]]
        self.assertEqual(len(qs), 12)


class SeedsOfOnePoint(unittest.TestCase):
    """Runs of one (g, k_n, Omega) with other seeds: the report gives their spread (the ensemble
    error) beside the time error; a point with one seed gets no such row."""

    def test_ensemble_error_beside_the_time_error(self):
        with tempfile.TemporaryDirectory() as t:
            root = Path(t) / "sweep"
            for s in range(4):
                synthetic.write_run(root / f"g10_kn100_f0.1_seed{s}", g=10, k_n=100, rotation_hz=0.1,
                                    seed=100 + s, noise=0.02)
            synthetic.write_run(root / "g20_kn100_f0.1", g=20, k_n=100, rotation_hz=0.1, seed=7)
            p = rheology(root, "--out", Path(t) / "r")
            self.assertEqual(p.returncode, 0, p.stdout + p.stderr)
            fj = json.loads((Path(t) / "r" / "fits.json").read_text())
            ens = fj["across"]["ensembles"]
            self.assertEqual(len(ens), 1)
            e = ens[0]
            self.assertEqual((e["g"], e["k_n"], e["rotation_hz"], len(e["runs"])), (10.0, 100.0, 0.1, 4))
            mus = [fj["runs"][n]["fits"]["origin_line"]["parameters"]["mu_0global"]["value"] for n in e["runs"]]
            self.assertAlmostEqual(e["mu_0global_mean"], float(np.mean(mus)), places=12)
            self.assertAlmostEqual(e["mu_0global_ensemble_error"], float(np.std(mus, ddof=1) / 2), places=12)
            self.assertGreater(e["mu_0global_time_error"], 0.0)
            self.assertIn("## Seeds of one point", (Path(t) / "r" / "report.md").read_text())


class BrokenInputs(unittest.TestCase):
    def test_run_without_fields_and_without_stderr(self):
        with tempfile.TemporaryDirectory() as t:
            root = Path(t) / "sweep"
            synthetic.write_run(root / "nostderr", g=10, k_n=100, rotation_hz=0.1, with_stderr=False)
            (root / "nofields").mkdir(parents=True)
            (root / "nofields" / "run.json").write_text(json.dumps({"steps": 1, "parameters": {}}))
            (root / "garbage").mkdir()
            (root / "garbage" / "fields.h5").write_text("not hdf5")
            p = rheology(root, "--out", Path(t) / "r")
            self.assertEqual(p.returncode, 0, p.stdout + p.stderr)
            text = (Path(t) / "r" / "report.md").read_text()
            self.assertIn("nofields: no fields.h5", text)
            self.assertIn("garbage: fields.h5 unreadable", text)
            fj = json.loads((Path(t) / "r" / "fits.json").read_text())
            f = fj["runs"]["nostderr"]["fits"]["origin_line"]
            self.assertTrue(f["ok"])
            self.assertFalse(f["weighted"])

    def test_fields_without_run_json(self):
        """A bare fields.h5 (no run.json): the numbers come from its scene attribute."""
        import h5py
        with tempfile.TemporaryDirectory() as t:
            root = Path(t) / "runs"
            synthetic.write_run(root / "bare", g=5, k_n=200, rotation_hz=0.2)
            (root / "bare" / "run.json").unlink()
            with h5py.File(root / "bare" / "fields.h5", "a") as f:
                f.attrs["scene"] = ('[scene]\nkind = "split_bottom"\n[gravity]\ng = 5.0\n'
                                    '[material]\nstiffness = 200.0\n[geometry]\nrotation_hz = 0.2\n')
            p = rheology(root, "--out", Path(t) / "r")
            self.assertEqual(p.returncode, 0, p.stdout + p.stderr)
            fj = json.loads((Path(t) / "r" / "fits.json").read_text())
            r = fj["runs"]["bare"]
            self.assertEqual((r["g"], r["k_n"], r["rotation_hz"], r["gammadot_c"]), (5.0, 200.0, 0.2, 2.0))
            m = 2000 * math.pi / 6 * 2.2e-3 ** 3
            self.assertAlmostEqual(r["kappa"], m * 5 / (200 * 2.2e-3))
            self.assertTrue(r["fits"]["origin_line"]["ok"])

    def test_empty_and_missing(self):
        with tempfile.TemporaryDirectory() as t:
            p = rheology(Path(t), "--out", Path(t) / "r")
            self.assertEqual(p.returncode, 1)  # nothing analysed, but a report all the same
            text = (Path(t) / "r" / "report.md").read_text()
            self.assertIn("not done", text)
            for name in PLOTS:
                self.assertTrue((Path(t) / "r" / name).is_file(), name)
            p = rheology(Path(t) / "does-not-exist")
            self.assertEqual(p.returncode, 2)
            self.assertIn("no such directory", p.stderr)


if __name__ == "__main__":
    unittest.main(verbosity=2)
