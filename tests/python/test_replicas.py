#!/usr/bin/python3
"""Replicas of a point in tools/rheology.py (issue 26 item 4, issue 31): synthetic runs of one
point with other seeds (tests/python/synthetic.py), whose tau carries a packing-to-packing part
that no stated (time) error shows, are combined per bin; the ensemble error recovers the known
spread (the time error alone does not cover it), with few replicas the time error is its floor;
tools/rheology.py fits the ensemble in place of its replicas, with the ensemble errors, and its
plots' error bars say which error they are. Copies of one run (same seed and fill, the same
packing file, or the same data) are refused with exit 2, naming the directories.

Run: /usr/bin/python3 tests/python/test_replicas.py (or tests/scripts/tools_python.sh)
"""
import json
import math
import shutil
import subprocess
import sys
import tempfile
import unittest
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(ROOT / "tools"))
import synthetic  # noqa: E402
from sbdem_tools.fields import FEW_REPLICAS, Ensemble, Run  # noqa: E402

NOISE, QUENCHED = 0.01, 0.02  # of mu: the time noise (stated) and the packing-to-packing part (not)


def rheology(*args):
    return subprocess.run(["/usr/bin/python3", str(ROOT / "tools" / "rheology.py"), *map(str, args)],
                          capture_output=True, text=True, timeout=300)


def replicas(root, n, name="g10_kn100_f0.1", seed0=100, **kw):
    for i in range(n):
        synthetic.write_run(root / f"{name}_r{i + 1}", g=10, k_n=100, rotation_hz=0.1, seed=seed0 + i, noise=NOISE,
                            quenched=QUENCHED, **kw)
    return [Run(root / f"{name}_r{i + 1}") for i in range(n)]


class Combination(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory()
        self.root = Path(self.tmp.name)

    def tearDown(self):
        self.tmp.cleanup()

    def test_ensemble_error_recovers_the_spread(self):
        n = 12
        assert n >= FEW_REPLICAS  # the spread alone, no floor
        ens = Ensemble("point", replicas(self.root, n))
        synthetic.write_run(self.root / "truth", g=10, k_n=100, rotation_hz=0.1, noise=0.0)
        truth = Run(self.root / "truth").get("mu")
        mu, err, t = ens.get("mu"), ens.stderr("mu"), ens.time_stderr("mu")
        m = np.isfinite(mu) & np.isfinite(truth)
        self.assertGreater(m.sum(), 100)
        expected = math.sqrt(NOISE ** 2 + QUENCHED ** 2) / math.sqrt(n)
        rms = math.sqrt(float(np.mean(err[m] ** 2)))
        self.assertLess(abs(rms / expected - 1), 0.1, f"ensemble error {rms:.4g}, expected {expected:.4g}")
        self.assertLess(abs(float(np.mean(t[m])) / (NOISE / math.sqrt(n)) - 1), 1e-6)  # the stated time error
        z = np.abs(mu[m] - truth[m])
        cover = float(np.mean(z <= err[m]))
        self.assertTrue(0.55 < cover < 0.8, f"the ensemble error covers the truth in {cover:.2f} of the bins")
        self.assertLess(float(np.mean(z <= t[m])), 0.5, "the time error alone should not cover the quenched part")

    def test_few_replicas_floor_and_grids(self):
        runs = replicas(self.root, 2)
        synthetic.write_run(self.root / "taller", g=10, k_n=100, rotation_hz=0.1, seed=7, noise=NOISE,
                            quenched=QUENCHED, height=0.018)  # one more z row, a bigger valid region
        runs.append(Run(self.root / "taller"))
        self.assertNotEqual(runs[0].z.shape, runs[2].z.shape)
        ens = Ensemble("point", runs)
        err, t = ens.stderr("mu"), ens.time_stderr("mu")
        m = np.isfinite(err)
        self.assertTrue(np.all(err[m] >= t[m]))
        x = np.array([r.get("mu")[: len(ens.r), : len(ens.z)] for r in runs])
        spread = x.std(axis=0, ddof=1) / math.sqrt(3)
        self.assertTrue(np.allclose(err[m], np.fmax(spread[m], t[m])))
        self.assertTrue(np.array_equal(ens.valid, runs[0].valid & runs[1].valid))  # valid in every replica


class Report(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory()
        cls.root = Path(cls.tmp.name) / "sweep"
        cls.n = 12
        replicas(cls.root, cls.n)
        synthetic.write_run(cls.root / "g20_kn100_f0.1", g=20, k_n=100, rotation_hz=0.1, seed=3)
        cls.out = Path(cls.tmp.name) / "report"
        cls.proc = rheology(cls.root, "--out", cls.out)
        cls.fj = json.loads((cls.out / "fits.json").read_text()) if cls.proc.returncode == 0 else None

    @classmethod
    def tearDownClass(cls):
        cls.tmp.cleanup()

    def test_ensemble_in_place_of_its_replicas(self):
        self.assertEqual(self.proc.returncode, 0, self.proc.stdout + self.proc.stderr)
        self.assertIn("13 run(s), 13 with shear-band bins, 1 replica ensemble(s)", self.proc.stdout)
        runs = self.fj["runs"]
        e = runs["g10_kn100_f0.1"]
        self.assertEqual(e["replicas"], self.n)
        self.assertTrue(e["in_fits"])
        for i in range(self.n):
            self.assertEqual(runs[f"g10_kn100_f0.1_r{i + 1}"]["replica_of"], "g10_kn100_f0.1")
            self.assertFalse(runs[f"g10_kn100_f0.1_r{i + 1}"]["in_fits"])
        pooled = sum(r["bins"] for r in runs.values() if r["in_fits"] and r["quasistatic_set"])
        self.assertEqual(self.fj["across"]["mu_pstar"]["n"], pooled)  # the ensemble's bins, once
        ens = self.fj["across"]["ensembles"][0]
        self.assertEqual((ens["name"], ens["replicas"]), ("g10_kn100_f0.1", self.n))
        # the ensemble fit's error sees the packing-to-packing spread that the time error misses
        self.assertGreater(ens["mu_0global_ensemble_fit_error"], 1.5 * ens["mu_0global_time_error"])
        self.assertIn("ensemble error max(s, t)", self.fj["error_rule"])
        self.assertIn("## Seeds of one point (replicas)", (self.out / "report.md").read_text())

    def test_error_bars_labelled(self):
        from sbdem_tools import rheology as rh  # the code of tools/rheology.py
        args = rh.argparse.Namespace(nu_min=0.0)
        rds, ens, _ = rh.load_units(self.root, "quasistatic", args, [])
        units = [rd for rd in rds if rd.replica_of is None] + ens
        for bars, want in (("ensemble", f"ensemble error over {self.n} replicas"),
                           ("time", f"time error ({self.n} replicas' mean)")):
            fig, ax = rh.plt.subplots()
            rh._error_bars(ax, units, "p_star", "mu", bars)
            labels = ax.get_legend_handles_labels()[1]
            rh.plt.close(fig)
            self.assertIn(f"error bars: {want}", labels)
            self.assertIn("error bars: time error (one run)", labels)


class Duplicates(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory()
        self.root = Path(self.tmp.name) / "sweep"

    def tearDown(self):
        self.tmp.cleanup()

    def refused(self, dirs, what):
        p = rheology(self.root, "--out", Path(self.tmp.name) / "report")
        self.assertEqual(p.returncode, 2, p.stdout + p.stderr)
        self.assertIn("copies of one run, not independent replicas", p.stderr)
        self.assertIn(what, p.stderr)
        for d in dirs:
            self.assertIn(str(self.root / d), p.stderr)
        return p

    def test_three_copies_of_one_run(self):
        synthetic.write_run(self.root / "a", g=10, k_n=100, rotation_hz=0.1, seed=5)
        shutil.copytree(self.root / "a", self.root / "b")
        shutil.copytree(self.root / "a", self.root / "c")
        self.refused(["a", "b", "c"], "its own fill with scene.seed = 5")

    def test_same_seed_or_same_packing_file(self):
        synthetic.write_run(self.root / "a", g=10, k_n=100, rotation_hz=0.1, seed=5, noise=0.02)
        synthetic.write_run(self.root / "b", g=10, k_n=100, rotation_hz=0.1, seed=6, noise=0.02)
        synthetic.write_run(self.root / "c", g=10, k_n=100, rotation_hz=0.1, seed=5, noise=0.03)  # other data
        p = self.refused(["a", "c"], "scene.seed = 5")
        self.assertNotIn(str(self.root / "b"), p.stderr)
        shutil.rmtree(self.root)
        for d, seed in (("a", 1), ("b", 2)):  # other seeds, but one prepared packing
            synthetic.write_run(self.root / d, g=10, k_n=100, rotation_hz=0.1, seed=seed,
                                packing="../_prepared/prep_base/prepared.h5")
        self.refused(["a", "b"], f"the packing {self.root / '_prepared/prep_base/prepared.h5'}")

    def test_same_data_without_provenance(self):
        synthetic.write_run(self.root / "a", g=10, k_n=100, rotation_hz=0.1, seed=5)
        j = json.loads((self.root / "a" / "run.json").read_text())
        for k in ("scene_as_run", "protocol"):
            j.pop(k)
        (self.root / "a" / "run.json").write_text(json.dumps(j))
        shutil.copytree(self.root / "a", self.root / "b")
        self.refused(["a", "b"], "identical fields.h5 data")

    def test_independent_seeds_accepted(self):
        replicas(self.root, 3)
        p = rheology(self.root, "--out", Path(self.tmp.name) / "report")
        self.assertEqual(p.returncode, 0, p.stderr)


if __name__ == "__main__":
    unittest.main(verbosity=2)
