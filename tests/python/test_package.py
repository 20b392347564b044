#!/usr/bin/python3
"""The Python tools as one package (issue 29), without a run: every console script of
tools/pyproject.toml names a main of the package that tools/<script> calls too; no script in
tools/ reaches into sys.path; sbdem_tools.schema reads `sbdem keys --json` (of $SBDEM_BIN, else
build/sbdem; those tests are skipped without one) and the sweep takes its shareable keys from
it: every key the old hand-kept lists share is still shared, no key a prepared packing must keep
(on_restart same_cell) is, and an sbdem without a schema falls back to the lists; sbdem_tools.paths
finds the clone's scenes.

Run: /usr/bin/python3 tests/python/test_package.py (or tests/scripts/tools_python.sh)
"""
import importlib
import json
import os
import re
import sys
import tomllib
import unittest
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
TOOLS = ROOT / "tools"
sys.path.insert(0, str(TOOLS))

from sbdem_tools import paths, schema, sweep  # noqa: E402

SBDEM = Path(os.environ.get("SBDEM_BIN") or ROOT / "build" / "sbdem")


class EntryPoints(unittest.TestCase):
    def test_console_scripts_are_package_mains(self):
        scripts = tomllib.loads((TOOLS / "pyproject.toml").read_text())["project"]["scripts"]
        for name in ("sbdem-sweep", "sbdem-rheology", "sbdem-fields", "sbdem-profile", "sbdem-work-precision"):
            self.assertIn(name, scripts)
        for name, target in scripts.items():
            module, func = target.split(":")
            self.assertTrue(callable(getattr(importlib.import_module(module), func)), f"{name} -> {target}")

    def test_tool_scripts_are_thin(self):
        for f in sorted(TOOLS.iterdir()):
            if not f.is_file() or not f.read_bytes().startswith(b"#!/usr/bin/python3"):
                continue
            text = f.read_text()
            self.assertNotIn("sys.path.insert", text, f"{f.name} reaches into sys.path")
            self.assertNotIn("spec_from_file_location", text, f"{f.name} loads a tool by path")
        for script, module in (("sweep", "sweep"), ("sbatch_run", "sbatch_run"), ("rheology.py", "rheology"),
                               ("fields.py", "maps"), ("profile.py", "profile"),
                               ("work_precision", "work_precision")):
            text = (TOOLS / script).read_text()
            self.assertIn(f"from sbdem_tools.{module} import main", text, script)
            self.assertLess(len(text.splitlines()), 20, f"tools/{script} is not a thin wrapper")


class Paths(unittest.TestCase):
    def test_clone(self):
        self.assertEqual(paths.inputs_dir(), ROOT / "inputs")
        self.assertEqual(paths.input_scene("demo.toml"), str(ROOT / "inputs" / "demo.toml"))
        self.assertEqual(paths.default_mpirun(), str(TOOLS / "mpirun"))


SAMPLE = {"format": "sbdem-keys", "version": 1, "sbdem": "0", "sections": [],
          "keys": [{"key": "scene.seed", "default": 1, "on_restart": "same_run", "settable": True},
                   {"key": "output.author", "default": None, "on_restart": "free", "settable": True},
                   {"key": "geometry.r_inner", "default": 0.01, "on_restart": "same_cell", "settable": True}]}


class SchemaDocument(unittest.TestCase):
    def test_parse(self):
        k = schema.parse(json.dumps(SAMPLE))
        self.assertEqual(k.default("scene.seed"), 1)
        self.assertEqual(k.default("output.author", "x"), "x")
        self.assertEqual(k.rule("geometry.r_inner"), "same_cell")
        self.assertIsNone(k.rule("no.such"))
        self.assertTrue(sweep.shareable_key("output.author", k))
        self.assertFalse(sweep.shareable_key("geometry.r_inner", k))
        self.assertFalse(sweep.shareable_key("scene.seed", k))

    def test_not_a_schema(self):
        with self.assertRaises(ValueError):
            schema.parse('{"format": "other"}')
        self.assertIsNone(schema.load(ROOT / "no_such_sbdem"))

    def test_fallback_without_schema(self):
        self.assertTrue(sweep.shareable_key("gravity.g", None))
        self.assertTrue(sweep.shareable_key("time.steps", None))
        self.assertFalse(sweep.shareable_key("particles.count", None))


@unittest.skipUnless(SBDEM.exists(), f"no sbdem at {SBDEM}")
class SchemaOfSbdem(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.keys = schema.load(SBDEM)

    def test_loaded(self):
        self.assertIsNotNone(self.keys, f"{SBDEM} keys --json")
        self.assertTrue(self.keys.has("preparation.packing"))
        self.assertEqual(self.keys.key("material.stiffness")["unit"], "N/m")
        self.assertEqual(self.keys.default("time.dt_fraction"), 50.0)
        self.assertEqual(self.keys.key("parallel.decomposition")["choices"][0], "auto")
        self.assertIs(schema.load(SBDEM), self.keys, "asked twice")

    def test_settable_matches_markdown(self):
        # docs/scene-keys.md is `sbdem keys`: the JSON names the same keys.
        md = (ROOT / "docs" / "scene-keys.md").read_text()
        sections = re.findall(r"^## \[([a-z_.]+)\]$", md, re.M)
        for sec in sections:
            self.assertTrue(any(k.startswith(sec + ".") for k in self.keys.settable()), sec)
        self.assertIn("averaging.dr", self.keys.settable())
        self.assertNotIn("walls.kind", self.keys.settable())

    def test_shareable_keys_from_the_schema(self):
        old = {k for k in self.keys.keys if sweep.shareable_key(k, None)}
        new = {k for k in self.keys.keys if sweep.shareable_key(k, self.keys)}
        self.assertLessEqual(old, new, f"no longer shared: {sorted(old - new)}")
        same_cell = {k for k in self.keys.keys if self.keys.rule(k) == "same_cell"}
        self.assertFalse(new & same_cell, f"shared though a packing must keep them: {sorted(new & same_cell)}")
        for k in ("scene.seed", "material.restitution", "particles.count", "geometry.fill_height"):
            self.assertNotIn(k, new)


if __name__ == "__main__":
    unittest.main(verbosity=1)
