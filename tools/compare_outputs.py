#!/usr/bin/python3
"""Bitwise comparison of two runs' outputs, for refactorings that must not change a bit.

Usage: tools/compare_outputs.py DIR_A DIR_B [FILE ...]

Compares, dataset by dataset, checkpoint.h5 (the particles and springs), fields.h5 (every
dataset: the grid and the fields) and prepared.h5 of two output directories (or the FILEs
named), exactly: the same shape, dtype and bytes (NaN equal to NaN of the same bits).
Attributes and strings that record the build, the time or the paths are not compared.
Exit status: 0 when everything compared is identical, 1 naming each difference.
"""
import sys
from pathlib import Path

import h5py
import numpy as np

DEFAULT = ("checkpoint.h5", "fields.h5", "prepared.h5")


def datasets(path):
    out = {}
    with h5py.File(path, "r") as f:
        def visit(name, obj):
            if isinstance(obj, h5py.Dataset) and obj.dtype.kind not in "OSU":
                out[name] = np.asarray(obj[()])
        f.visititems(visit)
    return out


def compare(a_path, b_path):
    a, b = datasets(a_path), datasets(b_path)
    problems = [f"{name}: only in {a_path}" for name in sorted(set(a) - set(b))]
    problems += [f"{name}: only in {b_path}" for name in sorted(set(b) - set(a))]
    for name in sorted(set(a) & set(b)):
        x, y = a[name], b[name]
        if x.shape != y.shape or x.dtype != y.dtype:
            problems.append(f"{name}: {x.shape} {x.dtype} against {y.shape} {y.dtype}")
        elif x.tobytes() != y.tobytes():
            n = int(np.count_nonzero(x.view(np.uint8) != y.view(np.uint8)))
            problems.append(f"{name}: {n} bytes differ")
    return len(set(a) & set(b)), problems


def main(argv):
    if len(argv) < 2:
        sys.exit(__doc__)
    da, db = Path(argv[0]), Path(argv[1])
    files = argv[2:] or [f for f in DEFAULT if (da / f).exists() or (db / f).exists()]
    status = 0
    for name in files:
        n, problems = compare(da / name, db / name)
        print(f"{name}: {n} datasets compared, {'identical' if not problems else 'DIFFERENT'}")
        for p in problems:
            print(f"  {p}")
        status |= bool(problems)
    return status


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
