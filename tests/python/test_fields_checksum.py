#!/usr/bin/python3
"""fields.h5 checksum, reader side (issue 31): sbdem_tools.fields.fields_checksum against the
definition written out by hand on a small file (byte order, sorted paths, strings skipped),
then on a synthetic run directory: a file with a correct checksum reads, one with a flipped
byte is refused by the reader and by the tools (rheology.py exit 2, profile.py, seed_coverage.py
exit non-zero), each naming the file; files without the attribute (older runs, the
validation/ ones) read as before.

Run: /usr/bin/python3 tests/python/test_fields_checksum.py (or tests/scripts/tools_python.sh)
"""
import subprocess
import sys
import tempfile
import unittest
import zlib
from pathlib import Path

import h5py
import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(ROOT / "tools"))
import synthetic  # noqa: E402
from sbdem_tools.fields import Run, fields_checksum  # noqa: E402

MISMATCH = "fields.h5 checksum mismatch: the file is corrupt"


def tool(name, *args):
    return subprocess.run(["/usr/bin/python3", str(ROOT / "tools" / name), *map(str, args)], capture_output=True,
                          text=True, timeout=300)


class Definition(unittest.TestCase):
    def test_by_hand(self):
        with tempfile.TemporaryDirectory() as t:
            path = Path(t) / "f.h5"
            with h5py.File(path, "w") as f:
                f["grid/r"] = np.array([0.5, 1.5], dtype=">f8")  # big-endian on disk
                f["fields/n"] = np.array([[1, 2], [3, 4]], dtype="<i4")
                f["fields/valid"] = np.array([1, 0], dtype=np.uint8)
                f["fields/label"] = "strings are skipped"
                f.create_dataset("empty", data=h5py.Empty("f8"))
                f.attrs["scene"] = "attributes are not covered"
            crc = 0
            for name, data in (("empty", None), ("fields/n", np.array([1, 2, 3, 4], "<i4")),
                               ("fields/valid", np.array([1, 0], "u1")), ("grid/r", np.array([0.5, 1.5], "<f8"))):
                crc = zlib.crc32(name.encode(), crc)
                if data is not None:
                    crc = zlib.crc32(data.tobytes(), crc)
            self.assertEqual(fields_checksum(path), crc)
            with h5py.File(path, "r") as f:
                self.assertEqual(fields_checksum(f), crc)


class OnARun(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory()
        self.root = Path(self.tmp.name) / "sweep"
        for i in range(3):
            synthetic.write_run(self.root / f"g10_seed{i}", g=10, k_n=100, rotation_hz=0.1, seed=i,
                                with_surface=True)
        self.run = self.root / "g10_seed0"
        self.file = self.run / "fields.h5"

    def tearDown(self):
        self.tmp.cleanup()

    def test_without_checksum_reads_as_before(self):
        self.assertTrue(Run(self.run).ok)
        for old in sorted((ROOT / "validation").glob("*/fields.h5")):
            r = Run(old.parent)
            self.assertTrue(r.ok, f"{old}: {r.error}")

    def test_good_checksum_reads(self):
        synthetic.add_checksum(self.file)
        r = Run(self.run)
        self.assertTrue(r.ok, r.error)
        self.assertFalse(r.corrupt)

    def test_flipped_byte_is_refused(self):
        synthetic.add_checksum(self.file)
        synthetic.flip_byte(self.file, "fields/tau", 17)
        r = Run(self.run)
        self.assertFalse(r.ok)
        self.assertTrue(r.corrupt)
        self.assertIn(MISMATCH, r.error)
        self.assertIn(str(self.file), r.error)
        p = tool("rheology.py", self.root, "--out", Path(self.tmp.name) / "report")
        self.assertEqual(p.returncode, 2, p.stdout + p.stderr)
        self.assertIn(MISMATCH, p.stderr)
        self.assertIn(str(self.file), p.stderr)
        for name, args in (("profile.py", [self.run]), ("seed_coverage.py", sorted(self.root.iterdir()))):
            p = tool(name, *args)
            self.assertNotEqual(p.returncode, 0, name)
            self.assertIn(MISMATCH, p.stderr, name)
            self.assertIn(str(self.file), p.stderr, name)


if __name__ == "__main__":
    unittest.main(verbosity=2)
