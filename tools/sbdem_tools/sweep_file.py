"""The sweep file (see sbdem_tools.sweep for its format): its points, expanded from [grid] and
[[point]] with replicas, the groups of points that share a prepared packing (which keys may
differ from sbdem's schema, sbdem_tools.schema), the point directories written with their
scene, point.json and the estimate of `sbdem info`.
"""
from __future__ import annotations

import hashlib
import itertools
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
from collections import Counter
from pathlib import Path

from . import schema, tomlio
from .paths import TOOLS_DIR, default_mpirun, default_sbdem
from .sweep_runs import (
    Lock, OUTPUT_FILES, SweepError, attempt_started, describe_exit, fmt_value, read_json, run_complete,
    run_failed, run_says, sanitize, usable_cores, write_json, write_text)


def sweep_command():
    """How a Slurm task runs this tool: tools/sweep with Debian's python from a clone or a
    `cmake --install` tree, else this interpreter with the installed package."""
    script = TOOLS_DIR / "sweep"
    if script.exists():
        return ["/usr/bin/python3", str(script)]
    return [sys.executable, "-m", "sbdem_tools.sweep"]

# Override keys that do not change how the cell is filled and settled: points differing only in
# these share one prepared packing. The run-length, output, averaging and decomposition keys
# come from sbdem's own schema (`sbdem keys --json`: the keys whose restart rule is may_change,
# free or grid, shareable_key); of the physics keys, the fill and settle ignore friction
# (off while settling), the rotation and the spin-up, and sbdem re-settles a packing whose g
# or k_n differ (SHAREABLE_PHYSICS, the sweep's own rule). SHAREABLE_PREFIXES and
# SHAREABLE_KEYS: the same set for an sbdem too old to print its schema.
SHAREABLE_PHYSICS = {"gravity.g", "material.stiffness", "material.friction", "geometry.rotation_hz",
                     "time.spinup_degrees"}
SHAREABLE_RULES = {"may_change", "free", "grid"}
SHAREABLE_PREFIXES = ("gravity.", "averaging.", "output.", "parallel.")
SHAREABLE_KEYS = {"material.stiffness", "material.friction", "geometry.rotation_hz",
                  "time.rotation_degrees", "time.spinup_degrees", "time.duration", "time.steps"}


def shareable_key(key, keys=None):
    """Whether points that differ in key may share a prepared packing (keys: the sbdem's
    schema.Schema, or None for the fallback lists)."""
    if keys is None or not keys.has(key):
        return key in SHAREABLE_KEYS or key.startswith(SHAREABLE_PREFIXES)
    return key in SHAREABLE_PHYSICS or keys.rule(key) in SHAREABLE_RULES


# Short names of keys in point names.
SHORT = {"gravity.g": "g", "material.stiffness": "kn", "geometry.rotation_hz": "f",
         "material.friction": "mup", "material.restitution": "e", "scene.seed": "seed",
         "geometry.fill_height": "H", "time.rotation_degrees": "deg", "particles.count": "N",
         "time.steps": "steps", "time.spinup_degrees": "spin"}
NAME_ORDER = ["gravity.g", "material.stiffness", "geometry.rotation_hz"]


# ---------------------------------------------------------------------------- the sweep file

class Point:
    def __init__(self, sweep, name, overrides, own_keys):
        self.sweep = sweep
        self.name = name
        self.overrides = overrides      # all overrides of this point (set + own + derived)
        self.own_keys = own_keys        # keys that vary (from grid / point)
        self.dir = sweep.out / name
        self.group = None               # PrepGroup or None
        self.origin = ""                # where its own keys are: "[grid]" or "[[point]] #N"
        self.replica = None             # {replica, replicas, replica_group, seed} of a replica
        self.packing_from = None        # name of the point whose prepared.h5 it starts from

    @property
    def lock(self):
        return Lock(self.dir / ".lock")


class PrepGroup:
    """Points that share a geometry and one prepared packing."""

    def __init__(self, sweep, name, geometry_overrides, points):
        self.sweep = sweep
        self.name = name
        self.geometry_overrides = geometry_overrides
        self.points = points
        self.dir = sweep.out / "_prepared" / name
        # Settle with the most common (g, k_n) of the points: those need no re-settling.
        combos = Counter((json.dumps(p.overrides.get("gravity.g")), json.dumps(p.overrides.get("material.stiffness")))
                         for p in points)
        g_json, k_json = combos.most_common(1)[0][0]
        self.overrides = dict(geometry_overrides)
        for key, js in (("gravity.g", g_json), ("material.stiffness", k_json)):
            v = json.loads(js)
            if v is not None:
                self.overrides[key] = v
        self.overrides["time.steps"] = 1  # settle, glue, write prepared.h5, one shear step
        self.overrides["output.snapshot_interval"] = 0.0

    @property
    def lock(self):
        return Lock(self.dir / ".lock")

    @property
    def packing(self):
        return self.dir / "prepared.h5"

    def complete(self):
        return run_complete(self.dir) and self.packing.exists()

    def failed(self):
        a = read_json(self.dir / "attempt.json")
        return bool(a) and not self.complete() and not self.interrupted() and \
            (a.get("exit_code") not in (None, 0) or run_failed(self.dir))

    def interrupted(self):
        """Stopped cleanly before its end (resumable from its checkpoint; never a failed run)."""
        a = read_json(self.dir / "attempt.json")
        return bool(a) and a.get("outcome") == "interrupted" and not self.complete() \
            and (self.dir / "checkpoint.h5").exists() and not run_failed(self.dir)


class Sweep:
    def __init__(self, path, out=None, ranks=None, jobs=None, sbdem=None, mpirun=None):
        self.path = Path(path).resolve()
        if not self.path.is_file():
            raise SweepError(f"{path}: no such sweep file")
        try:
            doc = tomlio.load(self.path)
        except (OSError, ValueError) as e:
            raise SweepError(f"{path}: {e}") from e
        self.doc = doc
        known = {"sweep", "set", "grid", "point", "slurm"}
        unknown = set(doc) - known
        if unknown:
            raise SweepError(f"{path}: unknown section(s) {sorted(unknown)}; expected {sorted(known)}")
        s = doc.get("sweep", {})
        known_s = {"name", "base", "out", "ranks", "jobs", "share_packing", "restart",
                   "averaging_interval_degrees", "snapshot_interval_degrees",
                   "checkpoint_interval_degrees", "description", "replicas"}
        unknown = set(s) - known_s
        if unknown:
            raise SweepError(f"{path}: [sweep]: unknown key(s) {sorted(unknown)}; expected {sorted(known_s)}")
        self.name = s.get("name", self.path.stem)
        if "base" not in s:
            raise SweepError(f"{path}: [sweep] base: missing (the base scene, relative to the sweep file)")
        self.base = (self.path.parent / s["base"]).resolve()
        if not self.base.is_file():
            raise SweepError(f"{path}: [sweep] base: {self.base}: no such scene file")
        try:
            self.base_doc = tomlio.load(self.base)
        except ValueError as e:
            raise SweepError(f"{self.base}: {e}") from e
        self.out = Path(out if out is not None else s.get("out", f"runs/{self.name}")).resolve()
        self.ranks = int(ranks if ranks is not None else s.get("ranks", 1))
        if self.ranks < 1:
            raise SweepError(f"{path}: ranks must be >= 1")
        cores = usable_cores()
        jobs_default = max(1, cores // self.ranks)
        self.jobs = int(jobs if jobs is not None else s.get("jobs", jobs_default))
        if self.jobs < 1:
            raise SweepError(f"{path}: jobs must be >= 1")
        self.cores = cores
        self.share_packing = bool(s.get("share_packing", True))
        self.restart = bool(s.get("restart", True))
        self.cadence = {k: float(s[k]) for k in ("averaging_interval_degrees", "snapshot_interval_degrees",
                                                   "checkpoint_interval_degrees") if k in s}
        self.replicas = self._replica_count(s.get("replicas", 1), "[sweep]")
        self.slurm = doc.get("slurm", {})
        self.sbdem = Path(sbdem or os.environ.get("SBDEM_BIN") or default_sbdem()).resolve()
        self.mpirun = mpirun or os.environ.get("SBDEM_MPIRUN") or default_mpirun()
        self.common = dict(doc.get("set", {}))
        self._check_overrides(self.common, "[set]")
        self.points = self._expand()
        self.groups = []
        self._packing_supported = None

    # ------------------------------------------------------------ expansion

    def _check_overrides(self, d, where):
        for k, v in d.items():
            if k in ("name", "replicas", "packing_from"):
                continue
            if "." not in k:
                raise SweepError(f"{self.path}: {where}: key '{k}' is not of the form section.key")
            if isinstance(v, dict):
                raise SweepError(f"{self.path}: {where}: '{k}': a value, not a table, expected")

    def _expand(self):
        rows = []  # (own overrides, explicit name or None, where in the sweep file)
        grid = self.doc.get("grid", {})
        if grid:
            self._check_overrides(grid, "[grid]")
            keys = list(grid)
            for k in keys:
                if not isinstance(grid[k], list) or not grid[k]:
                    raise SweepError(f"{self.path}: [grid] '{k}': a non-empty list of values expected")
            for combo in itertools.product(*(grid[k] for k in keys)):
                rows += self._replica_rows(dict(zip(keys, combo)), None, "[grid]", self.replicas)
        pts = self.doc.get("point", [])
        if not isinstance(pts, list):
            raise SweepError(f"{self.path}: 'point' must be an array of tables ([[point]])")
        packing_from = {}  # origin -> the point whose prepared packing it starts from
        for i, p in enumerate(pts):
            self._check_overrides(p, f"[[point]] #{i + 1}")
            own = {k: v for k, v in p.items() if k not in ("name", "replicas", "packing_from")}
            packing_from[f"[[point]] #{i + 1}"] = p.get("packing_from")
            n = self._replica_count(p.get("replicas", self.replicas), f"[[point]] #{i + 1}")
            rows += self._replica_rows(own, p.get("name"), f"[[point]] #{i + 1}", n)
        if not rows:
            raise SweepError(f"{self.path}: no points: give a [grid] or [[point]] entries")
        points, seen = [], {}
        for own, name, origin, replica in rows:
            name = sanitize(name) if name else self._name_of(own)
            group = name
            if replica:
                own = dict(own, **{"scene.seed": replica[2]})
                name = f"{name}_r{replica[0]}"
            if name in seen:
                raise SweepError(f"{self.path}: two points are both named '{name}' (same values?)")
            ov = dict(self.common)
            ov.update(own)
            ov.update(self._cadence_overrides(ov))
            p = Point(self, name, ov, list(own))
            p.origin = origin
            p.packing_from = packing_from.get(origin)
            if replica:
                p.replica = {"replica": replica[0], "replicas": replica[1], "replica_group": group,
                             "seed": replica[2]}
            seen[name] = p
            points.append(p)
        return points

    def _replica_count(self, n, where):
        if not isinstance(n, int) or isinstance(n, bool) or n < 1:
            raise SweepError(f"{self.path}: {where} replicas: a whole number >= 1 expected, got {n!r}")
        return n

    def _replica_rows(self, own, name, origin, n):
        """The rows of a point: itself (n = 1), or its n replicas (i, n, seed), seed = the
        point's scene.seed (else the base scene's, else sbdem's default 1) + i - 1."""
        if n == 1:
            return [(own, name, origin, None)]
        seed0 = own.get("scene.seed", self.common.get("scene.seed",
                                                      tomlio.get_dotted(self.base_doc, "scene.seed",
                                                                        self.sbdem_default("scene.seed", 1))))
        if not isinstance(seed0, int) or isinstance(seed0, bool):
            raise SweepError(f"{self.path}: {origin}: scene.seed: a whole number expected for replicas, got {seed0!r}")
        base = {k: v for k, v in own.items() if k != "scene.seed"}
        return [(base, name, origin, (i, n, seed0 + i - 1)) for i in range(1, n + 1)]

    @staticmethod
    def _name_of(own):
        if not own:
            return "base"
        keys = [k for k in NAME_ORDER if k in own] + [k for k in own if k not in NAME_ORDER]
        parts = []
        for k in keys:
            short = SHORT.get(k, k.split(".")[-1].replace("_", ""))
            parts.append(short + fmt_value(own[k]))
        return sanitize("_".join(parts))

    def _cadence_overrides(self, ov):
        """Cadences in degrees -> seconds at this point's rotation rate."""
        if not self.cadence:
            return {}
        doc = tomlio.apply_overrides(self.base_doc, ov)
        hz = tomlio.get_dotted(doc, "geometry.rotation_hz", 0.01)
        if not hz or hz <= 0:
            return {}
        sec_per_degree = 1.0 / (360.0 * hz)
        out = {}
        for k, target in (("averaging_interval_degrees", "averaging.interval"),
                          ("snapshot_interval_degrees", "output.snapshot_interval"),
                          ("checkpoint_interval_degrees", "output.checkpoint_interval")):
            if k in self.cadence and target not in ov:
                out[target] = float(f"{self.cadence[k] * sec_per_degree:.6g}")
        return out

    # ------------------------------------------------------------ validation

    def validate(self):
        """`sbdem check` on the scene of every point not yet done (the base scene with the
        point's overrides, without the shared packing, which does not exist yet), one after the
        other, before any point runs: a typo'd key or a bad value in [set], [grid] or a
        [[point]] is a SweepError naming the points, sbdem's message (the key and what is
        wrong) and where the key is. Nothing to check with when sbdem is not there."""
        if not self.sbdem.exists():
            return
        made_out = not self.out.exists()
        self.out.mkdir(parents=True, exist_ok=True)  # checked beside the points: relative paths alike
        check_root = Path(tempfile.mkdtemp(prefix=".sweep_check_", dir=self.out))
        problems = {}  # sbdem's message -> the points it is about
        try:
            for p in self.points:
                msg = None if run_complete(p.dir) else self._check_point(p, check_root)
                if msg:
                    problems.setdefault(msg, []).append(p.name)
        finally:
            shutil.rmtree(check_root, ignore_errors=True)
        if not problems:
            return
        if made_out:
            shutil.rmtree(self.out, ignore_errors=True)
        n = sum(len(v) for v in problems.values())
        raise SweepError(f"{self.path}: sbdem check refuses the scene of {n} point(s); no point was run:\n"
                         + "\n".join(f"  point{'s' if len(v) > 1 else ''} {', '.join(v)}: {msg}"
                                      for msg, v in problems.items()))

    def _check_point(self, p, root):
        """sbdem check's complaint about point p's scene (None if it passes)."""
        d = root / p.name
        d.mkdir(parents=True, exist_ok=True)
        scene = d / "scene.toml"
        write_text(scene, self.scene_text(self.point_overrides(p, with_packing=False), f"check of {p.name}"))
        try:
            r = subprocess.run([str(self.sbdem), "check", str(scene)], cwd=d, capture_output=True, text=True,
                               timeout=120)
        except (OSError, subprocess.TimeoutExpired) as e:
            return f"sbdem check could not run: {e}"
        if r.returncode == 0:
            return None
        text = r.stdout + r.stderr
        lines = [l for l in text.splitlines() if "error" in l] or text.splitlines()[-1:] or [f"exit {r.returncode}"]
        msg = "; ".join(l.replace(str(scene) + ": ", "").replace("sbdem: error: ", "") for l in lines)
        return msg + self._key_origin(p, msg)

    def _key_origin(self, p, msg):
        """ (key from [set] / [[point]] #N) for the override keys that sbdem's message names."""
        named = [k for k in p.overrides if k in msg or msg.startswith(k.split(".")[0] + ":")]
        where = [f"{k} from {p.origin if k in p.own_keys else '[set]'}" for k in named
                 if k in p.own_keys or k in self.common]
        return f" ({'; '.join(where)})" if where else ""

    # ------------------------------------------------------------ packing groups

    def keys_schema(self):
        """The scene schema of this sweep's sbdem (schema.Schema), None when it cannot say."""
        return schema.load(self.sbdem)

    def sbdem_default(self, key, fallback):
        """sbdem's default of key, from its schema (fallback without one)."""
        keys = self.keys_schema()
        return fallback if keys is None else keys.default(key, fallback)

    def packing_supported(self):
        """Does this sbdem read [preparation] packing? Its schema says; an sbdem too old to print
        one is asked to check a scene with the key (an unknown key is bad input)."""
        if self._packing_supported is None:
            self._packing_supported = False
            keys = self.keys_schema()
            if keys is not None:
                self._packing_supported = keys.has("preparation.packing")
            elif self.sbdem.exists():
                probe = tomlio.apply_overrides(self.base_doc, {"preparation.packing": "no-such-prepared.h5"})
                with tempfile.TemporaryDirectory(prefix="sbdem_sweep_") as tmp:
                    f = Path(tmp) / "probe.toml"
                    write_text(f, tomlio.dumps(probe))
                    try:
                        r = subprocess.run([str(self.sbdem), "check", str(f)], capture_output=True, text=True,
                                           timeout=60, cwd=tmp)
                        text = r.stdout + r.stderr
                        self._packing_supported = not re.search(r"preparation\.packing: unknown key", text)
                    except (OSError, subprocess.TimeoutExpired):
                        pass
        return self._packing_supported

    def plan_groups(self, read_only=False):
        """Group the points by geometry (their non-shareable overrides). read_only (--status):
        take whether the sweep shares packings from its sweep.json, run nothing."""
        self.groups = []
        if read_only:
            sj = read_json(self.out / "sweep.json") or {}
            if not sj.get("preparations"):
                return
            self._packing_supported = True
        base_kind = tomlio.get_dotted(self.base_doc, "scene.kind")
        base_packing = tomlio.get_dotted(self.base_doc, "preparation.packing")
        if not self.share_packing or base_kind != "split_bottom" or base_packing:
            return
        if any(p.overrides.get("preparation.packing") for p in self.points):
            return
        if not self.packing_supported():
            return
        by_key = {}
        keys = self.keys_schema()
        for p in self.points:
            geo = {k: v for k, v in p.overrides.items() if not shareable_key(k, keys)}
            by_key.setdefault(json.dumps(geo, sort_keys=True), (geo, []))[1].append(p)
        for key, (geo, pts) in by_key.items():
            name = "prep_" + (self._name_of(geo) if geo else "base")
            g = PrepGroup(self, name, geo, pts)
            for p in pts:
                p.group = g
            self.groups.append(g)

    # ------------------------------------------------------------ writing the directories

    def scene_text(self, overrides, title):
        doc = tomlio.apply_overrides(self.base_doc, overrides)
        # A relative packing path of the base scene is taken from the base scene's folder.
        pk = tomlio.get_dotted(doc, "preparation.packing")
        if pk and "preparation.packing" not in overrides and not os.path.isabs(pk):
            doc["preparation"]["packing"] = str((self.base.parent / pk).resolve())
        lines = [title, f"written by tools/sweep from {self.path}", f"base scene {self.base}",
                 "overrides:"] + [f"  {k} = {tomlio.format_value(v)}" for k, v in overrides.items()] + \
                ["(rewritten by tools/sweep; edit the sweep file, not this file)"]
        return tomlio.dumps(doc, "\n".join(lines))

    def point_overrides(self, p, with_packing=True):
        ov = dict(p.overrides)
        if with_packing and p.packing_from:
            ov["preparation.packing"] = os.path.relpath(self.out / p.packing_from / "prepared.h5", p.dir)
        elif with_packing and p.group is not None and not p.group.failed():
            ov["preparation.packing"] = os.path.relpath(p.group.packing, p.dir)
        return ov

    def write_point(self, p, estimate=True):
        """Create or refresh the point's directory. Returns its state note ('' or 'changed')."""
        p.dir.mkdir(parents=True, exist_ok=True)
        old = read_json(p.dir / "point.json")
        if run_complete(p.dir):
            return "changed" if self.changed(p, old) else ""
        ov = self.point_overrides(p)
        text = self.scene_text(ov, f"Scene of sweep point {p.name} (sweep {self.name})")
        if not (p.dir / "scene.toml").exists() or (p.dir / "scene.toml").read_text() != text:
            write_text(p.dir / "scene.toml", text)
        info = {
            "name": p.name, "sweep": self.name, "sweep_file": str(self.path), "base_scene": str(self.base),
            "overrides": p.overrides, "varied": {k: p.overrides[k] for k in p.own_keys},
            "packing": ov.get("preparation.packing"),
            "prep_group": p.group.name if p.group else None,
            "physics_sha256": self.physics_digest(p),
        }
        if p.replica:
            info.update(p.replica)
        if old and old.get("overrides") == p.overrides and old.get("physics_sha256") == info["physics_sha256"] \
                and "estimate" in old:
            info["estimate"] = old["estimate"]
        elif estimate:
            info["estimate"] = self.estimate(p.dir / "scene.toml")
        if info != old:
            write_json(p.dir / "point.json", info)
        return ""

    def physics_digest(self, p):
        """Digest of the point's scene (base scene with its overrides, without the packing path):
        a finished point whose digest no longer matches was run with another scene."""
        doc = tomlio.apply_overrides(self.base_doc, p.overrides)
        return hashlib.sha256(json.dumps(doc, sort_keys=True, default=str).encode()).hexdigest()

    def changed(self, p, old):
        """'' if the finished point p still is what the sweep asks for, else why not."""
        if not old:
            return ""
        if old.get("overrides") != p.overrides:
            return "the sweep file asks for other overrides"
        if old.get("physics_sha256") not in (None, self.physics_digest(p)):
            return "the base scene changed since it ran"
        return ""

    def write_group(self, g):
        """Write the preparation's scene. A finished preparation whose scene no longer is the
        one asked for (another base scene, other geometry overrides) is stale: its outputs are
        removed so that it runs again (the points that used it keep their finished runs)."""
        g.dir.mkdir(parents=True, exist_ok=True)
        text = self.scene_text(g.overrides, f"Preparation {g.name} (sweep {self.name}): fill, settle and glue "
                                            f"once for the points of this geometry (prep.json)")
        doc = tomlio.loads(text)
        doc.pop("averaging", None)  # nothing to average in one step
        header = "\n".join(l[2:] if l.startswith("# ") else l[1:] for l in text.splitlines() if l.startswith("#"))
        text = tomlio.dumps(doc, header)
        f = g.dir / "scene.toml"
        old = f.read_text() if f.exists() else None
        if old != text:
            try:
                same = old is not None and tomlio.loads(old) == doc
            except ValueError:
                same = False
            if not same and run_complete(g.dir):
                print(f"[sweep] preparation {g.name}: its scene changed; it will run again", file=sys.stderr)
                for name in OUTPUT_FILES + ("attempt.json",):
                    (g.dir / name).unlink(missing_ok=True)
            if not same or not run_complete(g.dir):
                write_text(f, text)
        info = {"name": g.name, "overrides": g.overrides, "points": [p.name for p in g.points]}
        if read_json(g.dir / "prep.json") != info:
            write_json(g.dir / "prep.json", info)

    def estimate(self, scene):
        """Particles and shear particle-steps from `sbdem info` (None when it cannot say)."""
        if not self.sbdem.exists():
            return None
        try:
            r = subprocess.run([str(self.sbdem), "info", str(scene)], capture_output=True, text=True,
                               timeout=120, cwd=scene.parent)
        except (OSError, subprocess.TimeoutExpired):
            return None
        if r.returncode != 0:
            msg = (r.stderr.strip() or r.stdout.strip()).splitlines()
            print(f"[sweep] warning: sbdem info rejects {scene}: {msg[-1] if msg else 'exit ' + str(r.returncode)}"
                  f" (the point will fail when run)", file=sys.stderr)
            return None
        est = {}
        m = re.search(r"^particles\s+(\d+)", r.stdout, re.M)
        if m:
            est["particles"] = int(m.group(1))
        m = re.search(r"^cost\s+([0-9.eE+-]+)\s+particle-steps", r.stdout, re.M)
        if m:
            est["particle_steps"] = float(m.group(1))
        m = re.search(r"settling adds about\s+([0-9.eE+-]+)\s+steps", r.stdout)
        if m and "particles" in est:
            est["settle_particle_steps"] = float(m.group(1)) * est["particles"]
        m = re.search(r"^run\s+(\d+)\s+steps", r.stdout, re.M)
        if m:
            est["steps"] = int(m.group(1))
        return est or None

    def prepare_dirs(self, estimate=True):
        self.out.mkdir(parents=True, exist_ok=True)
        self.plan_groups()
        for g in self.groups:
            self.write_group(g)
        notes = {}
        for p in self.points:
            notes[p.name] = self.write_point(p, estimate=estimate)
        write_json(self.out / "sweep.json", {
            "sweep_file": str(self.path), "name": self.name, "base_scene": str(self.base),
            "ranks": self.ranks, "points": [p.name for p in self.points],
            "preparations": {g.name: [p.name for p in g.points] for g in self.groups},
        })
        return notes

    # ------------------------------------------------------------ states

    def state(self, p):
        """(state, detail) of a point, read from its directory."""
        if not p.dir.exists():
            return "pending", ""
        if run_complete(p.dir):
            why = self.changed(p, read_json(p.dir / "point.json"))
            return ("changed", why) if why else ("done", "")
        if p.lock.held_elsewhere():
            return "running", ""
        a = read_json(p.dir / "attempt.json")
        if not a:
            return "pending", ""
        says, why = run_says(p.dir, since=attempt_started(a))
        if says == "failed":  # run.json's own words, whatever the launcher's status was
            st, detail = "failed", f"{describe_exit(a.get('exit_code'))}: {why}"[:160]
        elif a.get("outcome") == "interrupted":
            return "interrupted", f"stopped cleanly ({describe_exit(a.get('exit_code'))}), resumable"
        elif a.get("exit_code") is None:
            return "interrupted", f"started {a.get('started', '?')}"
        elif a["exit_code"] != 0:
            st, detail = "failed", describe_exit(a["exit_code"])
        else:
            return "interrupted", "exited 0 without a complete run.json"
        if a.get("physics_sha256") not in (None, self.physics_digest(p)):
            return "pending", "failed with another scene; the sweep file changed since"
        return st, detail
