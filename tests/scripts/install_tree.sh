#!/usr/bin/env bash
# Packaging (issues 17, 29): `cmake --install` into a scratch prefix puts the program, its man
# page (from --help), the scenes, the user tools and the documents (docs/ beside the README)
# in place, and not the developer tools; the installed sbdem reports its version and, from a
# directory outside the tree, finds an installed scene by name (`sbdem info demo`, with or
# without .toml; a name found nowhere is bad input naming where it looked), prints its schema
# (`sbdem keys --json`) and runs an installed scene on 2 ranks through the installed
# tools/mpirun; the installed tools/sweep and tools/fields.py run from there and find the
# installed sbdem on PATH; the Python tools install as a package with the README's line (pip
# into a virtual environment of Debian's python that sees Debian's packages, --no-deps
# --no-build-isolation, no network: skipped where python3-venv is missing) whose console
# scripts all answer --help, sbdem-fields draws the run's fields.h5 and sbdem-sweep writes
# Slurm scripts that run the installed package.
set -uo pipefail
: "${SBDEM_BIN:?}" "${SBDEM_BUILD_DIR:?}" "${SBDEM_SOURCE_DIR:?}"
fail() { echo "FAIL: $*" >&2; exit 1; }
work="$PWD/install_tree"
rm -rf "$work"
mkdir -p "$work"
cd "$work" || exit 1
prefix="$work/prefix"

cmake --install "$SBDEM_BUILD_DIR" --prefix "$prefix" >install.log 2>&1 || { cat install.log; fail "cmake --install"; }
for f in bin/sbdem share/man/man1/sbdem.1 share/sbdem/inputs/demo.toml share/sbdem/inputs/sweeps/laptop.toml \
         share/sbdem/tools/sweep share/sbdem/tools/mpirun share/sbdem/tools/sbdem_tools/sweep.py \
         share/sbdem/tools/pyproject.toml share/doc/sbdem/LICENSE share/doc/sbdem/README.md \
         share/doc/sbdem/CHANGELOG.md share/doc/sbdem/CITATION.cff share/doc/sbdem/docs/scene-keys.md \
         share/doc/sbdem/docs/ARCHITECTURE.md share/sbdem/tools/fields.py share/sbdem/tools/rheology.py \
         share/sbdem/tools/profile.py share/sbdem/tools/work_precision share/sbdem/tools/sbatch_run \
         share/sbdem/tools/sbdem_tools/schema.py; do
  [[ -e "$prefix/$f" ]] || fail "not installed: $f"
done
# Developer tools need a clone and a build directory: not installed (tools/demo builds one).
for t in test check_format check_layout fuzz setup bench cross_test slurm_test demo; do
  [[ -e "$prefix/share/sbdem/tools/$t" ]] && fail "developer tool installed: share/sbdem/tools/$t"
done
find "$prefix" -name '*.egg-info' | grep -q . && fail "a pip build's egg-info installed"
[[ -x "$prefix/share/sbdem/tools/sweep" && -x "$prefix/share/sbdem/tools/mpirun" ]] || fail "tools lost their x bit"
find "$prefix" -name __pycache__ | grep -q . && fail "__pycache__ installed"
"$prefix/bin/sbdem" --version >version.txt || fail "the installed sbdem --version"
head -1 version.txt
man=$prefix/share/man/man1/sbdem.1
head -1 "$man" | grep -q '^\.TH SBDEM 1' || fail "sbdem.1 is not a man page"
grep -q -- '--restart' "$man" && grep -q 'EXIT STATUS' "$man" || fail "sbdem.1 lacks the run options or the exit status"
if command -v man >/dev/null; then
  MANWIDTH=100 man -l "$man" 2>/dev/null | grep -q "sbdem run" || fail "man -l cannot render sbdem.1"
fi
echo "installed: bin/sbdem ($(head -1 version.txt)), share/man/man1/sbdem.1 ($(wc -l <"$man") lines), inputs, tools, docs"

# Outside the tree: scenes found by name in PREFIX/share/sbdem/inputs.
mkdir -p elsewhere
cd elsewhere || exit 1
inputs="$prefix/share/sbdem/inputs"
"$prefix/bin/sbdem" info demo >info.txt 2>&1 || { cat info.txt; fail "sbdem info demo (installed scene by name)"; }
grep -q "$inputs/demo.toml" info.txt || { cat info.txt; fail "sbdem info demo did not read $inputs/demo.toml"; }
"$prefix/bin/sbdem" check verify_collision.toml >check.txt 2>&1 || { cat check.txt; fail "sbdem check verify_collision.toml"; }
grep -q "^$inputs/verify_collision.toml: ok" check.txt || { cat check.txt; fail "sbdem check did not say which file it checked"; }
"$prefix/bin/sbdem" check no_such_scene >missing.txt 2>&1
rc=$?
[[ $rc == 2 ]] || { cat missing.txt; fail "a scene found nowhere: exit $rc, expected 2"; }
grep -q "looked for no_such_scene, $inputs/no_such_scene and $inputs/no_such_scene.toml" missing.txt ||
  { cat missing.txt; fail "the message does not name where sbdem looked"; }
echo "scene by name: sbdem info demo -> $inputs/demo.toml; a missing one: $(head -1 missing.txt)"
"$prefix/bin/sbdem" keys --json >keys.json || fail "sbdem keys --json"
/usr/bin/python3 - keys.json <<'PY' || fail "sbdem keys --json is not the schema"
import json, sys
d = json.load(open(sys.argv[1]))
assert d["format"] == "sbdem-keys", d.get("format")
k = {x["key"]: x for x in d["keys"]}
s = k["material.stiffness"]
assert s["type"] == "number" and s["unit"] == "N/m" and s["default"] == 100.0 and s["range"]["sign"] == "positive", s
assert k["parallel.decomposition"]["choices"][0] == "auto", k["parallel.decomposition"]
assert k["scene.seed"]["default"] == 1 and k["geometry.r_inner"]["on_restart"] == "same_cell"
assert all(x["description"] for x in d["keys"]), "a key without a description"
print(f"sbdem keys --json: {len(k)} keys, {len(d['sections'])} sections")
PY
# A short run of an installed scene on 2 ranks through the installed launcher, with a grid so
# that it writes fields.h5 (30 spheres settling in a box, 2000 steps).
PATH="$prefix/bin:$PATH" "$prefix/share/sbdem/tools/mpirun" -np 2 sbdem run verify_bed --set time.steps=2000 \
  --set averaging.dr=0.002 --set averaging.dz=0.002 --out bed >run.log 2>&1 ||
  { tail -20 run.log; fail "the installed sbdem run verify_bed on 2 ranks"; }
[[ -f bed/run.json && -f bed/fields.h5 && -f bed/log.txt ]] || { ls bed; fail "the installed run wrote no run.json, fields.h5 or log.txt"; }
grep -q '"ranks": 2' bed/run.json || fail "the installed run did not run on 2 ranks"
/usr/bin/python3 "$prefix/share/sbdem/tools/fields.py" bed --out bed/fields_tools.png >fields.log 2>&1 ||
  { cat fields.log; fail "the installed tools/fields.py on the run"; }
echo "installed run: 2 ranks, $(grep -c . run.log) lines of output; installed tools/fields.py: $(head -1 fields.log)"
cd "$work" || exit 1

# The installed tools/sweep with the installed sbdem on PATH (no clone, no build directory).
cat >s.toml <<TOML
[sweep]
name = "inst"
base = "$prefix/share/sbdem/inputs/verify_collision.toml"
out = "$work/sweep_out"
[[point]]
"material.restitution" = 0.5
TOML
PATH="$prefix/bin:$PATH" SBDEM_BIN="" "$prefix/share/sbdem/tools/sweep" s.toml >sweep.log 2>&1 ||
  { cat sweep.log; fail "the installed tools/sweep"; }
/usr/bin/python3 - "$work/sweep_out" "$prefix" <<'PY' || fail "the installed tools/sweep did not use the installed sbdem"
import json, sys
from pathlib import Path
info = json.loads(next(Path(sys.argv[1]).glob("*/point.json")).read_text())
assert info.get("estimate", {}).get("particles") == 2, info  # sbdem info of the installed sbdem ran
print("installed tools/sweep: point written, estimated by the installed sbdem (sbdem info)")
PY

# The pyproject package in a virtual environment (offline: Debian's setuptools and numpy/h5py).
if ! /usr/bin/python3 -c "import ensurepip, venv" 2>/dev/null; then
  echo "pyproject package: skipped (python3-venv not installed)"
else
  cp -r "$SBDEM_SOURCE_DIR/tools" pkgsrc  # pip builds in the source folder: not in the clone
  /usr/bin/python3 -m venv --system-site-packages venv >venv.log 2>&1 || { cat venv.log; fail "python3 -m venv"; }
  # README.md's line (offline: --no-deps and Debian's setuptools need no index).
  venv/bin/pip install --no-deps --no-build-isolation ./pkgsrc >pip.log 2>&1 ||
    { cat pip.log; fail "pip install ./tools (pyproject)"; }
  for e in sweep sbatch-run rheology fields profile work-precision; do
    venv/bin/sbdem-$e --help >"help_$e.txt" 2>&1 || { cat "help_$e.txt"; fail "sbdem-$e --help"; }
  done
  (cd elsewhere && PATH="$prefix/bin:$PATH" "$work/venv/bin/sbdem-fields" bed --out bed/fields_pkg.png) >pkgfields.log 2>&1 ||
    { cat pkgfields.log; fail "sbdem-fields on the installed run's fields.h5"; }
  [[ -s elsewhere/bed/fields_pkg.png ]] || fail "sbdem-fields wrote no picture"
  # The pip-installed package finds the installed sbdem's scenes and schema through PATH.
  (cd / && PATH="$prefix/bin:$PATH" SBDEM_BIN="" "$work/venv/bin/python" - "$prefix" <<'PY') || fail "the package does not find the installed sbdem's scenes or schema"
import sys
from pathlib import Path
from sbdem_tools import paths, schema
prefix = Path(sys.argv[1])
assert paths.inputs_dir() == prefix / "share/sbdem/inputs", paths.inputs_dir()
keys = schema.load(paths.default_sbdem())
assert keys is not None and keys.has("preparation.packing")
print(f"package: scenes in {paths.inputs_dir()}, schema of {paths.default_sbdem()} ({len(keys.keys)} keys)")
PY
  loc=$(cd / && "$work/venv/bin/python" -c "import sbdem_tools, os; print(os.path.dirname(sbdem_tools.__file__))")
  [[ $loc == "$work"/venv/* ]] || fail "sbdem_tools imported from $loc, not the virtual environment"
  PATH="$prefix/bin:$PATH" SBDEM_BIN="" venv/bin/sbdem-sweep s.toml --out "$work/sweep_pkg" --slurm pkg.sbatch >pkg.log 2>&1 ||
    { cat pkg.log; fail "sbdem-sweep --slurm"; }
  grep -q -- "-m sbdem_tools.sweep" pkg.sbatch || fail "the package's Slurm script does not run the package"
  grep -q -- "--sbdem $prefix/bin/sbdem" pkg.sbatch || fail "the package's sweep did not find the installed sbdem"
  echo "pyproject package: installed into a venv; its 6 console scripts answer --help, sbdem-fields draws the run,"
  echo "  sbdem-sweep runs and writes Slurm scripts that run the package"
fi
echo "install_tree: ok ($SECONDS s)"
