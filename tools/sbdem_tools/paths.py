"""Where the tools find sbdem, its launcher and its scenes, in each of the three places the
package runs from:
  - a clone: tools/sbdem_tools; sbdem is build/sbdem (else the one on PATH), the launcher
    tools/mpirun, the scenes inputs/;
  - a `cmake --install` tree: PREFIX/share/sbdem/tools/sbdem_tools; sbdem is the one on PATH
    (PREFIX/bin), the launcher PREFIX/share/sbdem/tools/mpirun, the scenes
    PREFIX/share/sbdem/inputs (the same layout one level up: TOOLS_DIR.parent / "inputs");
  - a pip install (site-packages/sbdem_tools): sbdem on PATH, its scenes where it was
    installed (BIN/../share/sbdem/inputs, as `sbdem run NAME` finds them), mpirun on PATH.
$SBDEM_BIN and $SBDEM_MPIRUN override the program and the launcher everywhere.
"""
from __future__ import annotations

import os
import shutil
from pathlib import Path

PACKAGE_DIR = Path(__file__).resolve().parent
TOOLS_DIR = PACKAGE_DIR.parent
REPO_DIR = TOOLS_DIR.parent  # a clone's top (in other trees: a folder without build/ or inputs/)


def default_sbdem():
    """build/sbdem of this clone, else sbdem on PATH (an installed copy of the tools), as a
    Path (the clone's build/sbdem when neither exists, so a message can name it)."""
    built = REPO_DIR / "build" / "sbdem"
    if built.exists():
        return built
    found = shutil.which("sbdem")
    return Path(found) if found else built


def sbdem_bin():
    """$SBDEM_BIN, else default_sbdem(), as text."""
    return os.environ.get("SBDEM_BIN") or str(default_sbdem())


def default_mpirun():
    """tools/mpirun beside this package (a clone or `cmake --install`), else mpirun."""
    wrapper = TOOLS_DIR / "mpirun"
    return str(wrapper) if wrapper.exists() else "mpirun"


def mpirun_bin():
    """$SBDEM_MPIRUN, else default_mpirun()."""
    return os.environ.get("SBDEM_MPIRUN") or default_mpirun()


def inputs_dir(sbdem=None):
    """The folder of sbdem's scenes: inputs/ of the clone or install tree this package is in,
    else PREFIX/share/sbdem/inputs of the sbdem given (or found), else None."""
    here = TOOLS_DIR.parent / "inputs"
    if here.is_dir():
        return here
    exe = Path(sbdem) if sbdem else Path(sbdem_bin())
    if not exe.exists():
        exe = Path(shutil.which(str(exe)) or exe)
    installed = exe.resolve().parent.parent / "share" / "sbdem" / "inputs"
    return installed if installed.is_dir() else None


def input_scene(name, sbdem=None):
    """The path of one of sbdem's scenes (name: "demo.toml"), as text, or the clone's path
    when none is found (so that the error names it)."""
    d = inputs_dir(sbdem)
    return str((d if d is not None else REPO_DIR / "inputs") / name)
