#!/usr/bin/env bash
# Packaging (issue 17): `cmake --install` into a scratch prefix puts the program, its man page
# (from --help), the scenes, the tools and the documents in place; the installed sbdem reports
# its version; the installed tools/sweep runs from there and finds the installed sbdem on
# PATH; the Python tools install as a package (pip into a virtual environment with Debian's
# packages visible, no network: skipped where python3-venv is missing) whose console script
# sbdem-sweep works and writes Slurm scripts that run the installed package.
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
         share/doc/sbdem/CHANGELOG.md share/doc/sbdem/CITATION.cff; do
  [[ -e "$prefix/$f" ]] || fail "not installed: $f"
done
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
  venv/bin/pip install --no-deps --no-build-isolation --no-index ./pkgsrc >pip.log 2>&1 ||
    { cat pip.log; fail "pip install ./tools (pyproject)"; }
  venv/bin/sbdem-sweep --help >help.txt 2>&1 || { cat help.txt; fail "sbdem-sweep --help"; }
  loc=$(cd / && "$work/venv/bin/python" -c "import sbdem_tools, os; print(os.path.dirname(sbdem_tools.__file__))")
  [[ $loc == "$work"/venv/* ]] || fail "sbdem_tools imported from $loc, not the virtual environment"
  PATH="$prefix/bin:$PATH" SBDEM_BIN="" venv/bin/sbdem-sweep s.toml --out "$work/sweep_pkg" --slurm pkg.sbatch >pkg.log 2>&1 ||
    { cat pkg.log; fail "sbdem-sweep --slurm"; }
  grep -q -- "-m sbdem_tools.sweep" pkg.sbatch || fail "the package's Slurm script does not run the package"
  grep -q -- "--sbdem $prefix/bin/sbdem" pkg.sbatch || fail "the package's sweep did not find the installed sbdem"
  echo "pyproject package: installed into a venv; sbdem-sweep runs and writes Slurm scripts that run the package"
fi
echo "install_tree: ok"
