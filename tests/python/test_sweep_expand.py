#!/usr/bin/python3
"""tools/sweep without running sbdem: sweep-file expansion (grid and points, names, overrides,
cadences in degrees), geometry groups for shared packings, the scene files written, sweep-file
errors, the TOML writer, and the Slurm script. Run by tests/scripts/sweep_tiny.sh.
"""
import json
import os
import subprocess
import sys
import tempfile
import tomllib
import unittest
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "tools"))
from sbdem_tools import sweep as sw  # noqa: E402
from sbdem_tools import tomlio  # noqa: E402

CELL = ROOT / "tests" / "data" / "sweep_tiny_cell.toml"


class Base(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory()
        self.dir = Path(self.tmp.name)

    def tearDown(self):
        self.tmp.cleanup()

    def sweep(self, text, **kw):
        f = self.dir / "s.toml"
        f.write_text(f'[sweep]\nbase = "{CELL}"\nout = "{self.dir / "out"}"\n' + text)
        kw.setdefault("sbdem", str(self.dir / "no-sbdem"))  # nothing is run
        return sw.Sweep(f, **kw)


class Expansion(Base):
    def test_grid_product_and_names(self):
        s = self.sweep('[grid]\n"gravity.g" = [1.0, 10.0]\n"material.stiffness" = [100.0, 1000.0, 1e4]\n')
        self.assertEqual(len(s.points), 6)
        names = [p.name for p in s.points]
        self.assertIn("g10_kn1000", names)
        self.assertIn("g1_kn10000", names)
        self.assertEqual(len(set(names)), 6)

    def test_points_and_canonical_name_order(self):
        s = self.sweep('[[point]]\n"material.stiffness" = 1000\n"geometry.rotation_hz" = 0.01\n"gravity.g" = 10\n'
                       '[[point]]\nname = "my point!"\n"gravity.g" = 5\n')
        self.assertEqual([p.name for p in s.points], ["g10_kn1000_f0.01", "my-point-"])
        self.assertEqual(s.points[0].overrides["material.stiffness"], 1000)

    def test_set_and_cadence_in_degrees(self):
        s = self.sweep('averaging_interval_degrees = 0.5\nsnapshot_interval_degrees = 9.0\n'
                       '[set]\n"time.rotation_degrees" = 40.0\n'
                       '[[point]]\n"geometry.rotation_hz" = 0.1\n[[point]]\n"geometry.rotation_hz" = 2.0\n')
        a, b = s.points
        self.assertEqual(a.overrides["time.rotation_degrees"], 40.0)
        self.assertAlmostEqual(a.overrides["averaging.interval"], 0.5 / 36.0, places=6)
        self.assertAlmostEqual(a.overrides["output.snapshot_interval"], 0.25, places=6)
        self.assertAlmostEqual(b.overrides["averaging.interval"], 0.5 / 720.0, places=8)
        self.assertNotIn("output.checkpoint_interval", a.overrides)

    def test_errors(self):
        bad = {
            '[[point]]\n"gravity.g" = 1\n[[point]]\n"gravity.g" = 1\n': "both named",
            '[grid]\n"gravity.g" = []\n': "non-empty list",
            '[[point]]\ngravity = 1\n': "section.key",
            '': "no points",
            'colour = "red"\n[[point]]\n"gravity.g" = 1\n': "unknown key",
        }
        for text, msg in bad.items():
            with self.subTest(text=text):
                with self.assertRaises(sw.SweepError) as e:
                    self.sweep(text)
                self.assertIn(msg, str(e.exception))
        f = self.dir / "t.toml"
        f.write_text('[sweep]\nbase = "missing.toml"\n[[point]]\n"gravity.g" = 1\n')
        with self.assertRaises(sw.SweepError) as e:
            sw.Sweep(f)
        self.assertIn("no such scene file", str(e.exception))


class Groups(Base):
    def test_points_share_a_geometry_unless_it_differs(self):
        s = self.sweep('[[point]]\n"gravity.g" = 1.0\n"geometry.rotation_hz" = 0.2\n'
                       '[[point]]\n"gravity.g" = 10.0\n"material.stiffness" = 1000.0\n'
                       '[[point]]\n"gravity.g" = 10.0\n'
                       '[[point]]\n"gravity.g" = 10.0\n"geometry.rotation_hz" = 0.5\n'
                       '[[point]]\n"gravity.g" = 10.0\n"geometry.fill_height" = 0.009\n')
        s._packing_supported = True
        s.plan_groups()
        self.assertEqual(len(s.groups), 2)
        base = next(g for g in s.groups if g.name == "prep_base")
        self.assertEqual(len(base.points), 4)
        # settled with the most common g and k_n of its points
        self.assertEqual(base.overrides["gravity.g"], 10.0)
        other = next(g for g in s.groups if g is not base)
        self.assertEqual(other.name, "prep_H0.009")
        self.assertEqual(other.overrides["geometry.fill_height"], 0.009)

    def test_no_sharing_when_unsupported_or_off(self):
        s = self.sweep('[[point]]\n"gravity.g" = 1.0\n[[point]]\n"gravity.g" = 2.0\n')
        s.plan_groups()  # sbdem not there: cannot tell it reads packings
        self.assertEqual(s.groups, [])
        s = self.sweep('share_packing = false\n[[point]]\n"gravity.g" = 1.0\n')
        s._packing_supported = True
        s.plan_groups()
        self.assertEqual(s.groups, [])

    def test_directories_and_scene_files(self):
        s = self.sweep('[set]\n"time.steps" = 100\n[[point]]\n"gravity.g" = 2.5\n"material.stiffness" = 300.0\n'
                       '[[point]]\n"gravity.g" = 7.0\n')
        s._packing_supported = True
        s.prepare_dirs(estimate=False)
        p = s.points[0]
        scene = tomllib.loads((p.dir / "scene.toml").read_text())
        self.assertEqual(scene["gravity"]["g"], 2.5)
        self.assertEqual(scene["material"]["stiffness"], 300.0)
        self.assertEqual(scene["time"]["steps"], 100)
        self.assertEqual(scene["geometry"]["r_inner"], 0.010)  # from the base scene
        self.assertEqual(scene["preparation"]["packing"], "../_prepared/prep_base/prepared.h5")
        info = json.loads((p.dir / "point.json").read_text())
        self.assertEqual(info["overrides"], {"time.steps": 100, "gravity.g": 2.5, "material.stiffness": 300.0})
        self.assertEqual(info["varied"], {"gravity.g": 2.5, "material.stiffness": 300.0})
        prep = tomllib.loads((s.out / "_prepared" / "prep_base" / "scene.toml").read_text())
        self.assertEqual(prep["time"]["steps"], 1)
        self.assertNotIn("averaging", prep)
        self.assertNotIn("packing", prep.get("preparation", {}))
        self.assertEqual(json.loads((s.out / "sweep.json").read_text())["points"], [p.name for p in s.points])
        # status: all pending, nothing written by --status
        text, counts = sw.status_table(s)
        self.assertEqual(counts["pending"], 2)
        # a finished point whose overrides change is 'changed', not rerun
        (p.dir / "run.json").write_text(json.dumps({"steps": 1, "parameters": {}}))
        self.assertEqual(s.state(p)[0], "done")
        s2 = self.sweep('[set]\n"time.steps" = 200\n[[point]]\n"gravity.g" = 2.5\n"material.stiffness" = 300.0\n')
        self.assertEqual(s2.state(s2.points[0])[0], "changed")

    def test_slurm_script(self):
        s = self.sweep('ranks = 2\n[slurm]\ntime = "1:00:00"\npartition = "short"\nsbatch = ["--mem=1G"]\n'
                       '[grid]\n"gravity.g" = [1.0, 2.0, 3.0]\n')
        s.prepare_dirs(estimate=False)
        f = self.dir / "job.sbatch"
        sw.slurm_script(s, f, ROOT / "tools" / "sweep")
        text = f.read_text()
        for line in ("#SBATCH --array=0-2", "#SBATCH --ntasks=2", "#SBATCH --time=1:00:00",
                     "#SBATCH --partition=short", "#SBATCH --mem=1G"):
            self.assertIn(line + "\n", text)
        self.assertIn("--point", text)
        self.assertTrue(os.access(f, os.X_OK))
        subprocess.run(["bash", "-n", str(f)], check=True)


class Toml(unittest.TestCase):
    def test_round_trip(self):
        doc = {"scene": {"kind": "particles", "seed": 3},
               "gravity": {"g": [0.0, 0.0, -9.81]},
               "material": {"stiffness": 1e4, "restitution": 0.875, "friction": 0.0},
               "particles": {"list": [{"position": [0.0, 0.0, 0.1], "radius": 1e-3, "fixed": False},
                                      {"position": [0.0, 0.0, 0.2], "radius": 1.1e-3, "fixed": True}]},
               "walls": [{"kind": "plane", "point": [0, 0, 0], "normal": [0, 0, 1]}],
               "output": {"name with space": "a \"quoted\" path\\x"}}
        text = tomlio.dumps(doc, "header line\nsecond")
        self.assertTrue(text.startswith("# header line\n# second\n"))
        self.assertEqual(tomllib.loads(text), doc)
        over = tomlio.apply_overrides(doc, {"material.stiffness": 100.0, "time.steps": 5})
        self.assertEqual(over["material"]["stiffness"], 100.0)
        self.assertEqual(over["time"]["steps"], 5)
        self.assertEqual(doc["material"]["stiffness"], 1e4)  # the original is untouched
        self.assertEqual(tomlio.loads(tomlio.dumps({"a": {"x": 0.1 + 0.2}}))["a"]["x"], 0.1 + 0.2)  # exact floats
        with self.assertRaises(ValueError):
            tomlio.apply_overrides(doc, {"scene.kind.x": 1})


if __name__ == "__main__":
    unittest.main(verbosity=2)
