#!/usr/bin/env bash
# Issue 18, item 9: a first day that works.
#  1. docs/scene-keys.md is `sbdem keys` (generated from the schema in the code), and every
#     key used by the shipped scenes is in it.
#  2. `sbdem check` on a sweep file says it is a sweep and names tools/sweep (it used to say
#     "point: unknown section").
#  3. `sbdem info` bases its time estimate on a speed measured now, and says which.
#  4. dr = 0.0044 (the demo with two-diameter bins) rounded to 0.0042 is said by check and info, not only in an HDF5 attribute
#     (run.json's averaging_grid says it too: script.restart_scene_as_run runs one).
set -uo pipefail
: "${SBDEM_BIN:?}" "${SBDEM_SOURCE_DIR:?}"
fail() { echo "FAIL: $*" >&2; exit 1; }
src=$SBDEM_SOURCE_DIR
"$SBDEM_BIN" keys >keys.md || fail "sbdem keys exited $?"
diff -u "$src/docs/scene-keys.md" keys.md >keys.diff ||
  fail "docs/scene-keys.md is not current: regenerate it with build/sbdem keys > docs/scene-keys.md ($(head -20 keys.diff))"
/usr/bin/python3 - "$src" keys.md <<'PY' || fail "a shipped scene uses a key the page does not list"
import glob, re, sys, tomllib
doc = open(sys.argv[2]).read()
listed = set()
for sec in re.finditer(r"^## \[\[?([a-z_.]+)\]?\]\n(.*?)(?=^## |\Z)", doc, re.S | re.M):
    for key in re.findall(r"^\| `([a-z_]+)` \|", sec.group(2), re.M):
        listed.add(sec.group(1) + "." + key)
n = 0
for path in glob.glob(sys.argv[1] + "/inputs/*.toml") + glob.glob(sys.argv[1] + "/tests/stability/*.toml"):
    scene = tomllib.load(open(path, "rb"))
    for sec, table in scene.items():
        entries = table if isinstance(table, list) else [table]
        for entry in entries:
            for key, value in entry.items():
                if sec == "particles" and key == "list":
                    for p in value:
                        for k in p:
                            assert "particles.list." + k in listed, (path, k)
                assert f"{sec}.{key}" in listed, (path, sec, key)
                n += 1
print(f"1. docs/scene-keys.md = sbdem keys; {len(listed)} keys listed, the {n} used by inputs/ all among them")
PY

out=$("$SBDEM_BIN" check "$src/inputs/sweeps/laptop.toml" 2>&1)
rc=$?
[[ $rc -eq 2 ]] && grep -q "this is a sweep file" <<<"$out" && grep -q "tools/sweep" <<<"$out" ||
  fail "check on a sweep file: exit $rc: $out"
echo "2. $(grep -o 'this is a sweep file.\{0,80\}' <<<"$out")..."

out=$("$SBDEM_BIN" info "$src/inputs/demo.toml" --set averaging.dr=0.0044 2>&1) || fail "info: $out"
grep -q "^speed .*particle-steps/s measured now on 1 rank" <<<"$out" || fail "info has no measured speed: $out"
grep -q "^time estimate " <<<"$out" || fail "info has no time estimate: $out"
echo "3. $(grep '^speed' <<<"$out" | cut -c1-120)..."
echo "   $(grep '^time estimate' <<<"$out" | cut -c1-100)..."
grep -q "^averaging .*dr 0.0042 m (10 bins; asked 0.0044 m)" <<<"$out" || fail "info does not say dr is 0.0042: $out"
out=$("$SBDEM_BIN" check "$src/inputs/demo.toml" --set averaging.dr=0.0044 2>&1) || fail "check demo: $out"
grep -q "averaging.dr: 0.0044 m does not tile the annulus .* 10 bins of 0.0042 m" <<<"$out" ||
  fail "check does not say dr is 0.0042: $out"
echo "4. $(grep -o 'averaging.dr: .*bins of 0.0042 m' <<<"$out")"
echo "first_day: ok"
