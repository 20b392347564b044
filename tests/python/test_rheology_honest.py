#!/usr/bin/python3
"""tools/rheology.py's honesty rules of issue 27 (items 3, 4 and 6) on synthetic run directories
(tests/python/synthetic.py): the paper sweep's first points (one quasi-static row, rate rows
at g 10, k_n 100) plus a dilute fast row and a valid bin alone in its row at the bottom:
- the quasi-static set is the lowest of rates that each have their own row, at 10 Omega/2pi;
  the rate rows feed mu(I);
- a dilute run (median nu of its band below 0.55) is marked, its own fits reported, and left
  out of every law (--keep-dilute keeps it in the rate fits);
- a valid bin with no valid bin beside it in its row is no bulk: out of the fits, blank in
  every map panel;
- a law whose parameters the data do not all constrain is not drawn, and its legend says why;
  colour by g, marker by k_n, one legend; the shape factors' plots;
- the report made again from the same files is the same (fits.json, bins.csv, report.md, PNG,
  PDF);
- --from-bins makes the quasi-static report again from a rheology bins.csv, and refuses a
  narrower file.

Run: /usr/bin/python3 tests/python/test_rheology_honest.py (or tests/scripts/rheology_honest.sh)
"""
import csv
import json
import subprocess
import sys
import tempfile
import unittest
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
sys.path.insert(0, str(HERE))
import synthetic  # noqa: E402

RHEOLOGY = ROOT / "tools" / "rheology.py"


def rheology(*args):
    return subprocess.run(["/usr/bin/python3", str(RHEOLOGY), *map(str, args)], capture_output=True, text=True,
                          timeout=300)


def is_png(path):
    with open(path, "rb") as f:
        return f.read(8) == b"\x89PNG\r\n\x1a\n"


def load_rheology():
    """The code of tools/rheology.py, the package's sbdem_tools.rheology, freshly loaded (so
    what one test replaces in it does not reach the next)."""
    import importlib
    sys.path.insert(0, str(ROOT / "tools"))
    import sbdem_tools.rheology as rh
    return importlib.reload(rh)


def add_shape_factors(run_dir):
    """The stress and fabric shape factors sbdem writes (synthetic values with errors)."""
    import h5py
    with h5py.File(run_dir / "fields.h5", "r+") as f:
        p = f["fields/p"][()]
        f["fields/stress_shape"] = -0.1 + 0.0 * p
        f["fields/stress_shape_stderr"] = 0.01 + 0.0 * p
        f["fields/fabric_shape"] = 0.05 + 0.0 * p
        f["fields/fabric_shape_stderr"] = 0.01 + 0.0 * p


class HonestReport(unittest.TestCase):
    """Issue 27 items 3, 4 and 6 in tools/rheology.py: laws the data do not fix are not drawn,
    the quasi-static set is the lowest rate of rows that each have their own, dilute runs are
    marked and left out of the law fits, a valid bin alone in its row is no bulk, the report is
    the same when made again, and --from-bins makes it again from a bins.csv."""

    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory()
        root = Path(cls.tmp.name) / "sweep"
        # the paper sweep's first points: one quasi-static row and two rate rows at g 10, k_n 100
        for name, f, seed in (("g10_kn100", 0.01, 1), ("rate_g10_f0.1", 0.1, 2), ("rate_g10_f0.5", 0.5, 3)):
            synthetic.write_run(root / name, g=10, k_n=100, rotation_hz=f, seed=seed)
        add_shape_factors(root / "g10_kn100")
        # a fast row whose band is dilute
        synthetic.write_run(root / "rate_g10_f2", g=10, k_n=100, rotation_hz=2.0, seed=4)
        import h5py
        with h5py.File(root / "rate_g10_f2" / "fields.h5", "r+") as h:
            h["fields/nu"][...] = 0.3 * (h["fields/valid"][()] > 0)
        # a valid bin alone in its row (the split of a glued bottom): the bottom row of one run
        # valid at one radius only
        with h5py.File(root / "g10_kn100" / "fields.h5", "r+") as h:
            v = h["fields/valid"][()]
            gd = h["fields/gammadot"][()]
            cls.lone = int(np.argmax(gd[:, 0]))
            v[:, 0] = 0
            v[cls.lone, 0] = 1
            h["fields/valid"][...] = v
        cls.root = root
        cls.out = Path(cls.tmp.name) / "report"
        cls.proc = rheology(root, "--out", cls.out)
        cls.fj = json.loads((cls.out / "fits.json").read_text()) if cls.proc.returncode == 0 else None

    @classmethod
    def tearDownClass(cls):
        cls.tmp.cleanup()

    def test_sets(self):
        self.assertEqual(self.proc.returncode, 0, self.proc.stdout + self.proc.stderr)
        runs = self.fj["runs"]
        # three rates once each: the quasi-static set is the lowest, at 10 Omega/2pi
        self.assertEqual([k for k, r in runs.items() if r["quasistatic_set"]], ["g10_kn100"])
        self.assertAlmostEqual(runs["g10_kn100"]["gammadot_c"], 0.1)
        self.assertEqual(sorted(k for k, r in runs.items() if r["rheology_set"]),
                         ["g10_kn100", "rate_g10_f0.1", "rate_g10_f0.5"])

    def test_dilute_run_marked_and_left_out(self):
        runs = self.fj["runs"]
        d = runs["rate_g10_f2"]
        self.assertTrue(d["dilute"])
        self.assertLess(d["nu_median"], 0.55)
        self.assertFalse(d["rheology_set"] or d["quasistatic_set"])
        self.assertTrue(d["fits"]["origin_line"]["ok"])  # its own fits are still reported
        self.assertFalse(any(r["dilute"] for k, r in runs.items() if k != "rate_g10_f2"))
        fitted = sum(r["bins"] for r in runs.values() if r["rheology_set"])
        self.assertEqual(self.fj["across"]["mu_I"]["n"], fitted)
        self.assertIn("dilute", self.fj["dilute_rule"])
        self.assertIn("rate_g10_f2: dilute", (self.out / "report.md").read_text())
        with open(self.out / "bins.csv") as fh:
            rows = list(csv.DictReader(fh))
        self.assertTrue(all(r["dilute"] == ("1" if r["run"] == "rate_g10_f2" else "0") for r in rows))
        # --keep-dilute keeps it in the rate fits
        out = Path(self.tmp.name) / "keep"
        p = rheology(self.root, "--out", out, "--keep-dilute", "--no-maps")
        self.assertEqual(p.returncode, 0, p.stderr)
        self.assertTrue(json.loads((out / "fits.json").read_text())["runs"]["rate_g10_f2"]["rheology_set"])

    def test_lone_valid_bin_is_no_bulk(self):
        r = self.fj["runs"]["g10_kn100"]
        self.assertEqual(r["bins_isolated"], 1)
        with open(self.out / "bins.csv") as fh:
            zs = {round(float(row["z_m"]), 9) for row in csv.DictReader(fh) if row["run"] == "g10_kn100"}
        rh = load_rheology()
        rds, _, _ = rh.load_units(self.root, "quasistatic", rh.argparse.Namespace(nu_min=0.0), [])
        rd = [u for u in rds if u.name == "g10_kn100"][0]
        self.assertFalse(rd.bulk[self.lone, 0])
        self.assertNotIn(round(float(rd.run.z[0]), 9), zs)
        self.assertTrue(is_png(self.out / "maps" / "g10_kn100.png"))
        # blank in every map panel
        from matplotlib.collections import QuadMesh
        from matplotlib.figure import Figure
        meshes, real = [], Figure.savefig

        def keep(fig, *a, **k):
            meshes.extend(c.get_array() for ax in fig.axes for c in ax.collections if isinstance(c, QuadMesh))
            return real(fig, *a, **k)

        Figure.savefig = keep
        try:
            rh.plot_map(Path(self.tmp.name) / "lone.png", rd, [])
        finally:
            Figure.savefig = real
        size = len(rd.run.z) * len(rd.run.r)
        meshes = [a for a in meshes if np.size(a) == size]  # not the colour bars' own meshes
        self.assertEqual(len(meshes), 4)
        for a in meshes:
            a = np.ma.asarray(a).reshape(len(rd.run.z), len(rd.run.r))  # (z, r): the maps draw the transpose
            self.assertTrue(np.ma.is_masked(a[0, self.lone]))
            self.assertTrue(np.ma.getmaskarray(a[0]).all())  # the whole row blank: it had no bulk bin
            self.assertFalse(np.ma.getmaskarray(a[1]).all())

    def test_unconstrained_law_not_drawn(self):
        """The plots draw a law's curve only when every parameter is constrained; otherwise the
        legend says which parameters are not."""
        rh = load_rheology()
        drawn = {}
        real_save = rh._save

        def spy(fig, path, made):
            ax = fig.axes[0]
            leg = ax.get_legend()
            drawn[Path(path).name] = ([ln.get_label() for ln in ax.lines],
                                      [t.get_text() for t in leg.get_texts()] if leg else [])
            real_save(fig, path, made)

        rh._save = spy
        args = rh.argparse.Namespace(nu_min=0.0, dense_nu=rh.DENSE_NU, keep_dilute=False, qs_max_hz=None,
                                     all_runs=False, I_star_max=None, fdev_p_window=2.0, error_bars="ensemble",
                                     from_bins=None, no_maps=True)
        out = Path(self.tmp.name) / "spy"
        rh.analyse(self.root, out, "quasistatic", args)
        laws = json.loads((out / "fits.json").read_text())["laws"]
        for png, law in (("mu_vs_pstar.png", "local_mu"), ("fdev_vs_pstar.png", "fabric"), ("mu_vs_I.png", "rate"),
                         ("mu_vs_fdev.png", "fabric_correlation"), ("nu_vs_pstar.png", "packing"),
                         ("mu_vs_I.png", "rate_log"), ("fdev_vs_I.png", "rate_fabric")):
            lines, legend = drawn[png]
            has_fit = any(lbl.startswith("fit: " + laws[law]["formula"]) for lbl in lines)
            self.assertEqual(has_fit, laws[law]["drawn"], f"{png}: lines {lines}")
            if laws[law]["done"] and not laws[law]["drawn"]:
                self.assertTrue(any("not drawn" in t and "not constrained" in t.replace("\n", " ") for t in legend),
                                legend)
        self.assertFalse(laws["local_mu"]["drawn"])  # one quasi-static run: p* over less than a decade
        # colour by g, marker by k_n, one legend, no colour bar of one value
        lines, legend = drawn["mu_vs_pstar.png"]
        self.assertIn("g = 10 m/s²", legend)
        self.assertIn("k_n = 100 N/m", legend)
        self.assertIn("error bars: time error (one run)", legend)

    def test_shape_factor_plots(self):
        for name in ("stress_shape_vs_pstar", "fabric_shape_vs_pstar"):
            self.assertTrue(is_png(self.out / f"{name}.png"), name)
            self.assertTrue((self.out / f"{name}.pdf").is_file(), name)
        with open(self.out / "bins.csv") as fh:
            row = next(r for r in csv.DictReader(fh) if r["run"] == "g10_kn100")
        self.assertAlmostEqual(float(row["stress_shape"]), -0.1)
        self.assertAlmostEqual(float(row["fabric_shape_stderr"]), 0.01)

    def test_made_again_the_same(self):
        out = Path(self.tmp.name) / "again"
        p = rheology(self.root, "--out", out)
        self.assertEqual(p.returncode, 0, p.stderr)
        for name in ("fits.json", "bins.csv", "report.md", "mu_vs_I.pdf", "mu_vs_I.png"):
            a, b = (self.out / name).read_bytes(), (out / name).read_bytes()
            if name == "report.md":
                a, b = a.replace(str(self.out).encode(), b""), b.replace(str(out).encode(), b"")
            self.assertEqual(a, b, name)

    def test_from_bins(self):
        """The report again from a (rheology) bins.csv: the quasi-static fits those of the fields."""
        wide = Path(self.tmp.name) / "wide"
        p = rheology(self.root, "--out", wide, "--mode", "rheology", "--no-maps")
        self.assertEqual(p.returncode, 0, p.stderr)
        again = Path(self.tmp.name) / "from_bins"
        p = rheology("--from-bins", wide / "bins.csv", "--out", again)
        self.assertEqual(p.returncode, 0, p.stdout + p.stderr)
        a = json.loads((again / "fits.json").read_text())
        for k, v in self.fj["parameters"].items():
            w = a["parameters"][k]
            self.assertEqual(v["constrained"], w["constrained"], k)
            if v["value"] is not None:
                # bins.csv keeps 10 digits: a parameter the data fix moves by far less than its
                # error; one they do not (a flat optimum) may move further
                if v["constrained"]:
                    self.assertAlmostEqual(v["value"], w["value"], delta=1e-3 * v["error"] + 1e-12, msg=k)
        self.assertEqual({k: r["bins"] for k, r in a["runs"].items()},
                         {k: r["bins"] for k, r in self.fj["runs"].items()})
        self.assertFalse((again / "maps").exists())
        # a quasi-static bins.csv cannot give the wider rheology selection
        p = rheology("--from-bins", self.out / "bins.csv", "--mode", "rheology", "--out", Path(self.tmp.name) / "x")
        self.assertEqual(p.returncode, 2)
        self.assertIn("holds the bins with gammadot >", p.stderr)


if __name__ == "__main__":
    unittest.main(verbosity=2)
