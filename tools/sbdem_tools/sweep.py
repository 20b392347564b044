"""tools/sweep: parameter sweeps of sbdem runs (one run directory per point).

A sweep file (TOML) names a base scene and the points:

    [sweep]
    name = "laptop"              # default: the sweep file's stem
    base = "laptop_cell.toml"    # base scene, relative to the sweep file
    out = "runs/laptop"          # output root, relative to the current directory
                                 # (default runs/<name>; --out overrides)
    ranks = 2                    # MPI ranks per run (--ranks overrides)
    jobs = 1                     # runs at once for --run (--jobs overrides); jobs*ranks <= cores
    share_packing = true         # one prepared filling per geometry (default true)
    restart = true               # continue an interrupted point from its checkpoint.h5
    # Cadences given as rotation angle, converted per point into the scene's seconds:
    averaging_interval_degrees = 0.1    # -> averaging.interval
    snapshot_interval_degrees = 10.0    # -> output.snapshot_interval
    checkpoint_interval_degrees = 30.0  # -> output.checkpoint_interval

    [set]                        # overrides applied to every point
    "time.rotation_degrees" = 50.0

    [grid]                       # the cartesian product of these lists ...
    "gravity.g" = [1.0, 10.0]
    "material.stiffness" = [100.0, 1000.0]

    [[point]]                    # ... and/or explicit points
    "gravity.g" = 10.0
    "material.stiffness" = 1000.0
    "geometry.rotation_hz" = 0.01
    # name = "..."               # optional; default from the values: g10_kn1000_f0.01
    # replicas = 4               # optional; default [sweep] replicas (default 1), see below
    # packing_from = "NAME"      # optional: start from point NAME's prepared.h5 (re-settled
                                 # under this point's g and k_n): for a fill that cannot fall
                                 # into soft contacts under strong gravity; waits for NAME

    [slurm]                      # options of --slurm (all optional)
    partition = "compute"
    account = "proj123"
    time = "24:00:00"
    nodes = 1                    # --nodes (default 1; "1-4" ranges are passed on as given)
    mpirun = "srun"              # MPI launcher inside the job (default: tools/mpirun); srun gets
                                 # --ntasks=R, any other launcher -np R
    throttle = 4                 # at most this many array tasks at once (--array=0-N%4)
    signal_seconds = 300         # --signal=B:TERM@300: the batch step gets SIGTERM 300 s before
                                 # the time limit and stops its run cleanly (0: no signal); and,
                                 # in case the signal comes late, each run gets
                                 # --set output.wall_limit=(time left - 300 s)
    requeue = true               # a point stopped cleanly before its end requeues its own task
                                 # (scontrol requeue; --requeue), up to max_requeues times
    max_requeues = 20
    setup = ["module load openmpi hdf5"]   # shell lines run before the point (environment)
    sbatch = ["--mem-per-cpu=2G"]   # extra #SBATCH lines

Each point's directory OUT/NAME holds scene.toml (the base scene with the overrides applied:
the exact scene run), point.json (the overrides, the sweep and the cost estimate), sweep.log
(each attempt: its command, everything the launcher and sbdem printed, its outcome), log.txt
(sbdem's own log of the run across its restarts),
attempt.json (the last attempt: command, start, end, exit code), and sbdem's outputs.

Replicas: `replicas = N` (in a [[point]], or in [sweep] as the default of every point, grid
points included) makes N independent fills of the point: points NAME_r1 .. NAME_rN, replica i
with scene.seed = S + i - 1, S the point's scene.seed (else [set]'s, else the base scene's,
else 1), so each has its own packing (its own preparation when packings are shared: the seed
is part of the geometry). They run like any point (locally and in the Slurm array); their
point.json says replica, replicas, replica_group (NAME) and seed, and tools/rheology.py
combines each group into one ensemble (per-bin mean and ensemble error). N = 1 is the point
itself, no suffix.

Before anything is written or run (--run, --prepare, --slurm, or the plain write of the
directories), every point's scene not yet done goes through `sbdem check`: a typo'd key or a
bad value in [set], [grid] or a [[point]] refuses the sweep (exit 2), naming the points, the key
and what is wrong.

Points that differ only in gravity, stiffness, rotation rate, run length, averaging or output
share a geometry: when sbdem supports [preparation] packing, one preparation run per geometry
(OUT/_prepared/NAME, settled with the most common g and k_n of its points) fills and settles
the cell once, and every point starts from its prepared.h5 (sbdem re-settles it when the
point's g or k_n differ). When the preparation fails, its points fill and settle themselves.

States, read from run.json's own words (completed, failed, resumable) and attempt.json:
done (run.json complete), running (its lock is held: by this sweep, another one, or a Slurm
task), failed (run.json says "failed", e.g. the overlap guard, or the last attempt exited
non-zero without a resumable run.json; a failed point is left alone by --run, --point and
--resubmit, never requeued, and run again from the start only with --retry-failed, or when the
sweep file now asks for another scene for it), interrupted (started, never finished, or stopped
cleanly before its end: a run.json of that attempt saying "resumable", sbdem's exit status 3;
the next --run, or a requeued or resubmitted Slurm task, continues it from its checkpoint),
pending, changed (done, but the sweep file now asks for other overrides: delete the directory
to run it again).

Stopping runs: the sweep asks a run to stop by signalling its launcher only, never the whole
process group: SIGUSR1 to mpirun/mpiexec and srun, which pass SIGUSR1 on to the ranks (Open
MPI's mpirun turns its own SIGTERM into a kill of the job and exits 1; srun, given SIGTERM,
kills the job step at once), and to tools/mpirun (which passes SIGTERM, SIGINT and SIGUSR1 on);
SIGTERM to other launchers. sbdem checkpoints and exits 3 on either.

Exit status of --run: 0 all points done; 1 a point failed (now or before) or is still to run; 2 bad sweep
file or command line; 3 no failure, but points stopped cleanly before their end (run the same
command again to continue them); 130 the sweep itself was interrupted.
"""
from __future__ import annotations

import argparse
import ctypes
import datetime as _dt
import errno
import fcntl
import hashlib
import itertools
import json
import math
import os
import re
import shlex
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path

from . import schema, tomlio
from .paths import TOOLS_DIR, default_mpirun, default_sbdem  # noqa: F401
from .slurm import parse_slurm_time, requeue_job, sbatch_header, slurm_seconds_left  # noqa: F401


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
SWEEP_LOG = "sweep.log"  # tools/sweep's capture of each attempt (sbdem's own is log.txt)
OUTPUT_FILES = ("run.json", "log.txt", "observables.h5", "particles.h5", "particles.xdmf", "fields.h5",
                "fields.xdmf", "checkpoint.h5", "prepared.h5")

EXIT_BAD_INPUT = 2
EXIT_STOPPED = 3  # sbdem: stopped cleanly before the end (signal, wall limit); resumable
EXIT_STOPPED_AT_START = 4  # sbdem: stopped before its first checkpoint (in the fill): run again
# Launchers that turn their own SIGTERM into a kill of the job but pass SIGUSR1 on to the ranks
# (Open MPI's mpirun; srun, which on SIGTERM kills the step; tools/mpirun passes either on).
USR1_LAUNCHERS = ("mpirun", "mpiexec", "orterun", "mpiexec.hydra", "mpiexec.openmpi", "mpirun.openmpi",
                  "srun")


class SweepError(Exception):
    """Bad sweep file or command line: exit 2 with this message."""


# ---------------------------------------------------------------------------- small helpers

def now_iso():
    return _dt.datetime.now().astimezone().isoformat(timespec="seconds")


def fmt_duration(s):
    if s is None or not math.isfinite(s):
        return "?"
    s = int(round(max(0.0, s)))
    h, r = divmod(s, 3600)
    m, sec = divmod(r, 60)
    return f"{h}:{m:02d}:{sec:02d}"


def fmt_value(v):
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return f"{v:g}"
    if isinstance(v, (list, tuple)):
        return "x".join(fmt_value(x) for x in v)
    return str(v)


def sanitize(s):
    return re.sub(r"[^A-Za-z0-9._+-]", "-", s)


def read_json(path):
    try:
        with open(path) as f:
            return json.load(f)
    except (OSError, ValueError):
        return None


def write_json(path, obj):
    tmp = Path(str(path) + ".tmp")
    with open(tmp, "w") as f:
        json.dump(obj, f, indent=2, sort_keys=False)
        f.write("\n")
    os.replace(tmp, path)


def write_text(path, text):
    tmp = Path(str(path) + ".tmp")
    with open(tmp, "w") as f:
        f.write(text)
    os.replace(tmp, path)


def usable_cores():
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not Linux
        return os.cpu_count() or 1


def tail(path, n=20):
    try:
        with open(path, errors="replace") as f:
            lines = f.readlines()
    except OSError:
        return "(no log)"
    return "".join(lines[-n:]).rstrip("\n")


def launcher_name(mpirun):
    """Basename of the launcher's executable (the first word of the mpirun string)."""
    words = shlex.split(str(mpirun))
    return os.path.basename(words[0]) if words else ""


def launch_command(mpirun, ranks):
    """The launcher's words with the rank count: srun --ntasks=R, any other launcher -np R."""
    words = shlex.split(str(mpirun))
    if launcher_name(mpirun) == "srun":
        return words + [f"--ntasks={ranks}"]
    return words + ["-np", str(ranks)]


def stop_signal_for(mpirun):
    """The signal that asks a run started by this launcher to checkpoint and stop."""
    return signal.SIGUSR1 if launcher_name(mpirun) in USR1_LAUNCHERS else signal.SIGTERM


def run_says(d, since=None):
    """What a run's own run.json says of it, in sbdem's words: ("done" | "failed" | "resumable"
    | "unknown", detail), or (None, "") without a run.json (or one older than `since`, a
    time.time()). sbdem writes "completed", "failed" (the failure's message), "resumable" and
    "exit_status"; a run.json of an sbdem before "resumable" counts as resumable when it says
    "stopped" and not "failed"."""
    f = Path(d) / "run.json"
    j = read_json(f)
    if not isinstance(j, dict):
        return None, ""
    try:
        if since is not None and f.stat().st_mtime < since - 1.0:
            return None, ""
    except OSError:
        return None, ""
    if j.get("failed") or j.get("exit_status") not in (None, 0, EXIT_STOPPED):
        return "failed", str(j.get("failed") or f"exit status {j.get('exit_status')}")
    if j.get("completed", True) is not False and "steps" in j and "parameters" in j:
        return "done", ""
    if j.get("resumable") is True or ("resumable" not in j and j.get("stopped")):
        return "resumable", str(j.get("stopped", ""))
    return "unknown", ""


def stopped_resumably(d, since=None):
    """A run.json written (after `since`, a time.time()) by a run that stopped cleanly before
    its end (a stop signal or its wall limit: "resumable": true), with the checkpoint to
    continue it. A run that failed (run.json "failed") never is, checkpoint or not."""
    return run_says(d, since)[0] == "resumable" and (Path(d) / "checkpoint.h5").exists()


def run_failed(d):
    """The run.json in d says the run failed (sbdem's run-time failure, exit 1)."""
    return run_says(d)[0] == "failed"


def outcome(d, rc, since):
    """'done', 'interrupted' (stopped cleanly, resumable) or 'failed' of a finished attempt,
    from its exit code and its run.json's own words (the launcher's status can hide sbdem's:
    Open MPI's mpirun exits 1 after a clean stop)."""
    if rc == 0 and run_complete(d):
        return "done"
    if rc is not None and rc >= 0 and rc != EXIT_BAD_INPUT and stopped_resumably(d, since):
        return "interrupted"
    if rc == EXIT_STOPPED_AT_START:  # nothing to continue: the point starts again
        return "interrupted"
    return "failed"


def run_complete(d):
    """A run directory whose run.json (written last by sbdem) is complete. A run stopped by a
    signal or its wall limit writes run.json with "completed": false: not complete."""
    j = read_json(Path(d) / "run.json")
    return isinstance(j, dict) and "steps" in j and "parameters" in j and j.get("completed", True) is not False


class Lock:
    """An flock on a file: held while a point (or preparation) runs, by whichever process
    runs it (this sweep, another one, a Slurm task). Released when that process ends."""

    def __init__(self, path):
        self.path = Path(path)
        self.fd = None

    def acquire(self, blocking=False):
        self.path.parent.mkdir(parents=True, exist_ok=True)
        fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | (0 if blocking else fcntl.LOCK_NB))
        except OSError as e:
            os.close(fd)
            if e.errno in (errno.EAGAIN, errno.EACCES):
                return False
            raise
        self.fd = fd
        os.ftruncate(fd, 0)
        os.write(fd, f"{socket.gethostname()} {os.getpid()}\n".encode())
        return True

    def release(self):
        if self.fd is not None:
            try:
                fcntl.flock(self.fd, fcntl.LOCK_UN)
            finally:
                os.close(self.fd)
                self.fd = None

    def held_elsewhere(self):
        if self.fd is not None:
            return False
        if not self.path.exists():
            return False
        if self.acquire(blocking=False):
            self.release()
            return False
        return True


def _die_with_parent():
    """preexec_fn: the child gets SIGTERM when the sweep process dies (even by SIGKILL), so an
    interrupted sweep leaves no run behind writing into a directory the next sweep resumes."""
    try:
        libc = ctypes.CDLL("libc.so.6", use_errno=True)
        libc.prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
    except OSError:
        pass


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


def attempt_started(a):
    """time.time() of an attempt's start (attempt.json "started", ISO 8601), None if unknown."""
    try:
        return _dt.datetime.fromisoformat(a["started"]).timestamp()
    except (KeyError, TypeError, ValueError):
        return None


def describe_exit(rc):
    if rc is None:
        return "no exit code"
    if rc < 0:
        try:
            return f"killed by {signal.Signals(-rc).name}"
        except ValueError:
            return f"killed by signal {-rc}"
    meaning = {1: "run-time failure", 2: "bad input", 3: "stopped cleanly, resumable",
               4: "stopped before its first checkpoint, runs again from the start"}.get(rc, "")
    return f"exit code {rc}" + (f" ({meaning})" if meaning else "")


# ---------------------------------------------------------------------------- running

class Task:
    """One sbdem run (a point or a preparation) started in the background."""

    def __init__(self, sweep, kind, name, directory, lock, ranks, mpirun):
        self.sweep = sweep
        self.kind = kind  # "point" | "prep"
        self.name = name
        self.dir = Path(directory)
        self.lock = lock
        self.ranks = ranks
        self.mpirun = mpirun
        self.proc = None
        self.log = None
        self.t0 = None
        self.restart = None
        self.outcome = None
        self.extra_args = []  # more sbdem arguments (a Slurm task's wall limit)
        self.point = None     # the Point of a point task (its scene's digest goes to attempt.json)

    def command(self):
        cmd = launch_command(self.mpirun, self.ranks) + [str(self.sweep.sbdem), "run", "scene.toml", "--out", "."]
        if self.restart:
            cmd += ["--restart", self.restart]
        return cmd + self.extra_args

    def start(self, allow_restart=True):
        if not self.lock.acquire(blocking=False):
            return False
        if run_complete(self.dir):
            self.lock.release()
            return False
        self.restart = None
        prev = read_json(self.dir / "attempt.json")
        # a run that failed would fail again from its last good checkpoint (same bits): afresh
        if allow_restart and self.sweep.restart and prev and (self.dir / "checkpoint.h5").exists() \
                and not run_failed(self.dir):
            self.restart = "checkpoint.h5"
        else:
            for f in OUTPUT_FILES:
                (self.dir / f).unlink(missing_ok=True)
            for f in self.dir.glob("particles_restart_*"):
                f.unlink()
        self.log = open(self.dir / SWEEP_LOG, "a")  # sbdem writes log.txt itself
        cmd = self.command()
        self.log.write(f"\n=== tools/sweep {now_iso()} on {socket.gethostname()}: {shlex.join(cmd)}"
                       f" (in {self.dir})\n")
        self.log.flush()
        self.t0 = time.time()
        attempt = {"command": cmd, "cwd": str(self.dir), "host": socket.gethostname(), "pid": os.getpid(),
                   "started": now_iso(), "exit_code": None, "restart": self.restart}
        if self.point is not None:
            attempt["physics_sha256"] = self.sweep.physics_digest(self.point)
        write_json(self.dir / "attempt.json", attempt)
        self.proc = subprocess.Popen(cmd, cwd=self.dir, stdout=self.log, stderr=subprocess.STDOUT,
                                     stdin=subprocess.DEVNULL, start_new_session=True,
                                     preexec_fn=_die_with_parent)
        return True

    def poll(self):
        return self.proc.poll()

    def finish(self, rc):
        wall = time.time() - self.t0
        self.outcome = outcome(self.dir, rc, self.t0)
        self.log.write(f"=== tools/sweep: {describe_exit(rc)} after {wall:.1f} s: {self.outcome}\n")
        self.log.close()
        a = read_json(self.dir / "attempt.json") or {}
        a.update({"finished": now_iso(), "exit_code": rc, "wall_seconds": wall, "outcome": self.outcome})
        write_json(self.dir / "attempt.json", a)
        self.lock.release()
        return wall

    def retry_fresh(self):
        """A restart that sbdem refused (bad input: the checkpoint does not continue the scene):
        run from the start instead."""
        return self.start(allow_restart=False)

    def terminate(self):
        """Ask the run to checkpoint and stop: the launcher's stop signal, to the launcher only
        (signalling the whole group would also hit mpirun, which then kills the job)."""
        if self.proc and self.proc.poll() is None:
            try:
                os.kill(self.proc.pid, stop_signal_for(self.mpirun))
            except ProcessLookupError:
                pass

    def kill(self):
        if self.proc and self.proc.poll() is None:
            try:
                os.killpg(self.proc.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass


class Interrupted(Exception):
    pass


class Queue:
    """The local queue: J runs at once, each of R ranks."""

    def __init__(self, sweep, jobs, only=None, progress_every=30.0, out=sys.stdout, retry_failed=False):
        self.sweep = sweep
        self.retry_failed = retry_failed
        self.failed_before = []  # points that failed in an earlier sweep, not run again
        self.jobs = jobs
        self.only = only
        self.progress_every = progress_every
        self.outf = out
        self.t0 = time.time()
        self.running = []
        self.finished = []   # (point, wall, run.json) of points finished by this sweep
        self.failed = []
        self.stopped = []    # points that stopped cleanly before their end (resumable)
        self.skipped_busy = set()
        self._waiting = []

    def say(self, msg):
        try:
            print(msg, file=self.outf, flush=True)
        except BrokenPipeError:  # the reader went away (| head): the sweep goes on, silently
            self.outf = open(os.devnull, "w")

    def _task_of(self, p):
        t = Task(self.sweep, "point", p.name, p.dir, p.lock, self.sweep.ranks, self.sweep.mpirun)
        t.point = p
        return t

    def _task_of_group(self, g):
        return Task(self.sweep, "prep", g.name, g.dir, g.lock, self.sweep.ranks, self.sweep.mpirun)

    def run(self, prep_only=False):
        sw = self.sweep
        points = [p for p in sw.points if self.only is None or p.name in self.only]
        if prep_only:
            points = []
        todo, done0, changed = self._sort_points(points)
        self.total = len(points)
        self.done = done0
        groups = {p.group for p in todo if p.group is not None}
        prep_todo = [g for g in sw.groups if (prep_only or g in groups) and not g.complete()]
        self.say(f"[sweep] {sw.name}: {len(todo)} point(s) to run, {len(prep_todo)} preparation(s); "
                 f"{self.jobs} at once x {sw.ranks} rank(s) on {sw.cores} core(s); output {sw.out}")
        waiting_prep = list(prep_todo)
        # longest first (by sbdem info's cost estimate): the stiff points do not end up last
        waiting = sorted(todo, key=lambda p: -(self._cost(p) or 0.0))
        self._waiting = waiting
        last_progress = 0.0

        def handler(signum, frame):
            raise Interrupted(signal.Signals(signum).name)

        old = {s: signal.signal(s, handler) for s in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)}
        try:
            while waiting_prep or waiting or self.running:
                # start what can start
                while len(self.running) < self.jobs:
                    t = self._next(waiting_prep, waiting)
                    if t is None:
                        break
                    self.running.append(t)
                    what = "preparation" if t.kind == "prep" else "point"
                    self.say(f"[sweep] start {what} {t.name}" + (" (restart from checkpoint.h5)" if t.restart else ""))
                    last_progress = 0.0
                # reap
                changed_state = False
                for t in list(self.running):
                    rc = t.poll()
                    if rc is None:
                        continue
                    self.running.remove(t)
                    wall = t.finish(rc)
                    changed_state = True
                    if rc == EXIT_BAD_INPUT and t.restart:
                        self.say(f"[sweep] {t.name}: sbdem refused to restart from checkpoint.h5; running it afresh")
                        if t.retry_fresh():
                            self.running.append(t)
                            continue
                    self._finished(t, rc, wall)
                if not self.running and not self._startable(waiting_prep, waiting):
                    if waiting_prep or waiting:
                        # everything left is locked by another process (another sweep, Slurm)
                        time.sleep(2.0)
                    else:
                        break
                if changed_state or time.time() - last_progress >= self.progress_every:
                    self.progress()
                    last_progress = time.time()
                time.sleep(0.2)
        except Interrupted as e:
            self.say(f"[sweep] interrupted ({e}): stopping {len(self.running)} run(s); "
                     f"run the same command again to continue")
            for t in self.running:
                t.terminate()
            deadline = time.time() + 20
            for t in self.running:
                while t.poll() is None and time.time() < deadline:
                    time.sleep(0.1)
                t.kill()
                t.proc.wait()
                t.finish(None if t.proc.returncode is None else t.proc.returncode)
                a = read_json(t.dir / "attempt.json") or {}
                a["exit_code"] = None
                a["interrupted"] = True
                write_json(t.dir / "attempt.json", a)
            self.running = []
            return 130
        finally:
            for s, h in old.items():
                signal.signal(s, h)
        self.progress()
        if self.failed:
            self.say(f"[sweep] finished with {len(self.failed)} failed point(s): "
                     + ", ".join(f"{n} ({describe_exit(rc)})" for n, rc in self.failed))
            return 1
        if prep_only:
            bad = [g.name for g in sw.groups if not g.complete()]
            self.say(f"[sweep] preparations: {len(sw.groups) - len(bad)} done" + (f", failed: {', '.join(bad)}" if bad else ""))
            return 1 if bad else 0
        left = [p.name for p in points if sw.state(p)[0] not in ("done", "changed")]
        if self.failed_before:
            self.say(f"[sweep] {len(self.failed_before)} point(s) failed before and were not run again: "
                     + ", ".join(p.name for p in self.failed_before) + " (--retry-failed runs them afresh)")
        if left:
            self.say(f"[sweep] not done: {', '.join(left)}")
            if all(sw.state(p)[0] == "interrupted" for p in points if p.name in left):
                self.say("[sweep] every point not done stopped cleanly and can be resumed: run the same command again")
                return EXIT_STOPPED
            return 1
        kept = f" ({len(changed)} of them 'changed': finished with an older sweep file, kept)" if changed else ""
        self.say(f"[sweep] all {len(points)} points done in {fmt_duration(time.time() - self.t0)}{kept}")
        return 0

    def _sort_points(self, points):
        """(to run, how many done, changed) of points, saying which are skipped and why. A point
        that failed is not run again (its failure would repeat) unless retry_failed."""
        sw = self.sweep
        todo, done0, changed, kept = [], 0, [], []
        for p in points:
            st, detail = sw.state(p)
            if st == "done":
                done0 += 1
            elif st == "changed":
                changed.append(p)
                self.say(f"[sweep] {p.name}: finished, but {detail}: kept, not run again"
                         f" (delete {p.dir} to run it with the sweep as it is now)")
            elif st == "failed" and not self.retry_failed:
                kept.append(p)
                self.say(f"[sweep] {p.name}: failed ({detail}): not run again (--retry-failed runs it afresh)")
            else:
                todo.append(p)
        if done0:
            self.say(f"[sweep] {done0} of {len(points)} points already done: skipped")
        self.failed_before = kept
        return todo, done0, changed

    def _startable(self, waiting_prep, waiting):
        return any(not g.lock.held_elsewhere() for g in waiting_prep) or any(
            self._ready(p, waiting_prep) and not p.lock.held_elsewhere() for p in waiting)

    def _ready(self, p, waiting_prep):
        if p.packing_from:  # waits for the point whose packing it takes, unless that failed
            src = next((q for q in self.sweep.points if q.name == p.packing_from), None)
            if src is not None and not run_complete(src.dir) and self.sweep.state(src)[0] != "failed":
                return False
        g = p.group
        if g is None or g.complete() or g.failed():
            return True
        return False  # its preparation is still to run (here or elsewhere)

    def _next(self, waiting_prep, waiting):
        for g in list(waiting_prep):
            if g.complete():
                waiting_prep.remove(g)
                continue
            if any(t.kind == "prep" and t.name == g.name for t in self.running):
                continue
            t = self._task_of_group(g)
            self.sweep.write_group(g)
            if t.start(allow_restart=g.interrupted()):
                waiting_prep.remove(g)
                return t
        for p in list(waiting):
            if not self._ready(p, waiting_prep):
                continue
            self.sweep.write_point(p)  # the packing decision is final now
            t = self._task_of(p)
            if run_complete(p.dir):
                waiting.remove(p)
                self.done += 1
                continue
            if t.start():
                waiting.remove(p)
                return t
            if p.name not in self.skipped_busy:
                self.say(f"[sweep] {p.name} is being run by another process: waiting for it")
                self.skipped_busy.add(p.name)
        return None

    def _finished(self, t, rc, wall):
        if t.kind == "prep":
            g = next(g for g in self.sweep.groups if g.name == t.name)
            if rc == 0 and g.complete():
                self.say(f"[sweep] preparation {t.name} done in {wall:.0f} s: {len(g.points)} point(s) start from "
                         f"{os.path.relpath(g.packing, self.sweep.out)}")
            elif t.outcome == "interrupted":
                held = [p for p in self._waiting if p.group is g]
                for p in held:
                    self._waiting.remove(p)
                    self.stopped.append(p.name)
                self.say(f"[sweep] STOPPED preparation {t.name} before its end ({describe_exit(rc)}): resumable; "
                         f"its {len(held)} point(s) wait for it: run the same command again")
            else:
                self.say(f"[sweep] preparation {t.name} FAILED ({describe_exit(rc)}): its points fill and settle"
                         f" themselves. Log tail ({t.dir / SWEEP_LOG}):\n{indent(tail(t.dir / SWEEP_LOG))}")
            return
        p = next(p for p in self.sweep.points if p.name == t.name)
        if t.outcome == "interrupted":
            self.stopped.append(p.name)
            j = read_json(p.dir / "run.json") or {}
            self.say(f"[sweep] STOPPED {p.name} before its end ({describe_exit(rc)}: {j.get('stopped', '?')}); "
                     f"interrupted, resumable: run the same command again to continue it from its checkpoint")
            return
        if rc == 0 and run_complete(p.dir):
            self.done += 1
            self.finished.append((p, wall, read_json(p.dir / "run.json")))
            j = self.finished[-1][2]
            self.say(f"[sweep] done {p.name} in {wall:.0f} s ({j.get('particles', '?')} particles, "
                     f"{j.get('steps', '?')} steps, {j.get('particle_steps_per_second', 0):.3g} particle-steps/s)")
        else:
            self.failed.append((p.name, rc))
            self.say(f"[sweep] FAILED {p.name}: {describe_exit(rc)}; log tail ({p.dir / SWEEP_LOG}):\n"
                     f"{indent(tail(p.dir / SWEEP_LOG))}")

    def progress(self):
        used = time.time() - self.t0
        n_run = len([t for t in self.running if t.kind == "point"])
        n_prep = len([t for t in self.running if t.kind == "prep"])
        eta = self.eta()
        rate = ""
        if self.finished:
            ps = sum((j or {}).get("particle_steps_per_second", 0) * (j or {}).get("wall_seconds", 0)
                     for _, _, j in self.finished)
            w = sum((j or {}).get("wall_seconds", 0) for _, _, j in self.finished)
            if w > 0:
                rate = f", {ps / w:.3g} particle-steps/s per run"
        self.say(f"[sweep] {self.done}/{self.total} done, {n_run} running"
                 + (f" (+{n_prep} preparation)" if n_prep else "")
                 + f", {len(self.failed) + len(self.failed_before)} failed"
                 + (f", {len(self.stopped)} stopped (resumable)" if self.stopped else "")
                 + f"; {fmt_duration(used)} used, "
                 + (f"about {fmt_duration(eta)} left" if eta is not None else "time left unknown until a point finishes")
                 + rate)

    def eta(self):
        """Remaining wall time: the cost (particle-steps, from sbdem info) of what is left, at the
        finished points' wall seconds per estimated particle-step, over the J slots."""
        num = den = 0.0
        for p, wall, _ in self.finished:
            c = self._cost(p)
            if c:
                num += wall
                den += c
        if den <= 0:
            return None
        sec_per_ps = num / den
        left = 0.0
        running = {t.name: t for t in self.running if t.kind == "point"}
        for p in self.sweep.points:
            if self.only is not None and p.name not in self.only:
                continue
            st = "running" if p.name in running else self.sweep.state(p)[0]
            if st in ("done", "changed", "failed"):
                continue
            c = self._cost(p)
            if not c:
                return None
            s = c * sec_per_ps
            if p.name in running:
                s = max(0.0, s - (time.time() - running[p.name].t0))
            left += s
        return left / max(1, self.jobs)

    @staticmethod
    def _cost(p):
        info = read_json(p.dir / "point.json") or {}
        est = info.get("estimate") or {}
        c = est.get("particle_steps")
        if c is None:
            return None
        if not info.get("packing"):
            c += est.get("settle_particle_steps", 0.0)
        return c


def indent(text, pre="    "):
    return "\n".join(pre + l for l in text.splitlines())


# ---------------------------------------------------------------------------- one point (Slurm)

class Foreground:
    """The run of a Slurm array task (--point), stopped cleanly on request: SIGTERM or SIGINT
    to this process (the batch step: Slurm's --signal=B:TERM@SECONDS before the time limit, or
    scancel --signal=TERM --batch) asks the run in progress to checkpoint and stop; a request
    before a run starts keeps it from starting."""

    def __init__(self):
        self.task = None
        self.stop_requested = None  # the signal's name

    def install(self):
        def handler(signum, frame):
            self.stop_requested = signal.Signals(signum).name
            print(f"[sweep] {signal.Signals(signum).name}: stopping the run cleanly", flush=True)
            if self.task is not None:
                self.task.terminate()

        signal.signal(signal.SIGTERM, handler)
        signal.signal(signal.SIGINT, handler)

    def run(self, t, allow_restart=True):
        """Starts t and waits for it: its exit code, or None when t could not start (lock held
        or already complete) or a stop was requested before it started."""
        if self.stop_requested:
            return None
        if not t.start(allow_restart=allow_restart):
            return None
        self.task = t
        if self.stop_requested:  # the signal came while it was starting
            t.terminate()
        rc = t.proc.wait()
        self.task = None
        return rc


def wall_limit_args(sweep, point_overrides):
    """A Slurm task's backstop to --signal: sbdem's own [output] wall_limit, set to stop
    signal_seconds before the job's time limit (Slurm may deliver the warning signal late, or,
    seen with Slurm 22.05 after a requeue, at once), or the scene's own limit if shorter."""
    job, margin = os.environ.get("SLURM_JOB_ID"), slurm_options(sweep).get("signal_seconds", 300)
    if not job or not margin:
        return []
    left = slurm_seconds_left(job)
    if left is None or left <= margin:
        return []
    limit = float(left - margin)
    own = point_overrides.get("output.wall_limit", tomlio.get_dotted(sweep.base_doc, "output.wall_limit"))
    if isinstance(own, (int, float)) and 0 < own < limit:
        return []
    return ["--set", f"output.wall_limit={limit:g}"]


def requeue_this_task(sweep, name, directory=None):
    """A point stopped cleanly before its end in a Slurm task: requeue the task (its job) so it
    continues from the checkpoint, unless [slurm] requeue = false, max_requeues is reached or
    the point's run.json says it failed (a failure is never requeued: it would fail again).
    Returns a line saying what was done."""
    if directory is not None and run_failed(directory):
        return f"its run.json says it failed: not requeued ({name})"
    job = os.environ.get("SLURM_JOB_ID")
    if not job:
        return "not a Slurm job: run the point again to continue it"
    if not sweep.slurm.get("requeue", True):
        return f"[slurm] requeue = false: resubmit with tools/sweep {sweep.path} --resubmit SCRIPT"
    count = int(os.environ.get("SLURM_RESTART_COUNT", "0") or 0)
    limit = int(sweep.slurm.get("max_requeues", 20))
    if count >= limit:
        return f"requeued {count} times already ([slurm] max_requeues = {limit}): not again"
    ok, said = requeue_job(job)
    if not ok:
        return f"scontrol requeue {job} failed: {said}"
    return f"requeued job {job} (restart {count + 1} of at most {limit}): it continues from the checkpoint"


def run_one(sweep, name, retry_failed=False):
    """Run one point in the foreground (a Slurm array task): its preparation first if needed
    (under the preparation's lock: the first task of a geometry prepares, the others wait).
    Returns 0 (done), 3 (stopped cleanly before its end: resumable; the task requeues itself
    under Slurm), 1 (failed, now or before, or busy elsewhere) or sbdem's failure status. A point
    that failed before is not run again unless retry_failed (or $SBDEM_SWEEP_RETRY_FAILED=1, which
    --resubmit --retry-failed gives the tasks); a failed point never requeues its task."""
    p = next((p for p in sweep.points if p.name == name), None)
    if p is None:
        raise SweepError(f"{sweep.path}: no point named '{name}'")
    st, detail = sweep.state(p)
    if st in ("done", "changed"):
        print(f"[sweep] {name}: {st}: nothing to do", flush=True)
        return 0
    retry_failed = retry_failed or os.environ.get("SBDEM_SWEEP_RETRY_FAILED") == "1"
    if st == "failed" and not retry_failed:
        print(f"[sweep] {name}: failed before ({detail}): not run again (--retry-failed runs it afresh)", flush=True)
        return 1
    fg = Foreground()
    fg.install()

    def stopped(what):
        print(f"[sweep] {name}: {what} stopped before its end; {requeue_this_task(sweep, name, p.dir)}",
              flush=True)
        return EXIT_STOPPED

    g = p.group
    if g is not None and not g.complete() and not g.failed():
        lock = g.lock
        print(f"[sweep] {name}: waiting for preparation {g.name}", flush=True)
        lock.acquire(blocking=True)
        try:
            if not g.complete() and not g.failed():
                lock.release()
                t = Task(sweep, "prep", g.name, g.dir, g.lock, sweep.ranks, sweep.mpirun)
                sweep.write_group(g)
                t.extra_args = wall_limit_args(sweep, g.overrides)
                resume = g.interrupted()
                rc = fg.run(t, allow_restart=resume)
                if rc is not None:
                    t.finish(rc)
                    print(f"[sweep] preparation {g.name}: {describe_exit(rc)}", flush=True)
                    if t.outcome == "interrupted":
                        return stopped(f"preparation {g.name}")
                elif fg.stop_requested:
                    return stopped(f"preparation {g.name}")
                else:  # another task took it between release and start: wait for it
                    lock.acquire(blocking=True)
        finally:
            lock.release()
    if fg.stop_requested:
        return stopped("the task")
    sweep.write_point(p)
    t = Task(sweep, "point", p.name, p.dir, p.lock, sweep.ranks, sweep.mpirun)
    t.point = p
    t.extra_args = wall_limit_args(sweep, p.overrides)
    rc = fg.run(t)
    if rc is None:
        if fg.stop_requested:
            return stopped("the task")
        if run_complete(p.dir):
            print(f"[sweep] {name}: done", flush=True)
            return 0
        print(f"[sweep] {name}: is being run by another process", file=sys.stderr, flush=True)
        return 1
    if rc == EXIT_BAD_INPUT and t.restart and not fg.stop_requested:
        t.finish(rc)
        print(f"[sweep] {name}: sbdem refused to restart from checkpoint.h5; running it afresh", flush=True)
        rc = fg.run(t, allow_restart=False)
        if rc is None:
            return stopped("the task") if fg.stop_requested else 1
    wall = t.finish(rc)
    print(f"[sweep] {name}: {describe_exit(rc)} after {wall:.0f} s: {t.outcome}", flush=True)
    if t.outcome == "interrupted":
        return stopped("the point")
    if t.outcome != "done":
        print(tail(p.dir / SWEEP_LOG), flush=True)
    return 0 if t.outcome == "done" else (rc if rc and rc > 0 else 1)


# ---------------------------------------------------------------------------- Slurm script

SLURM_KEYS = {"partition", "time", "mpirun", "sbatch", "job_name", "account", "nodes", "throttle",
              "signal_seconds", "requeue", "max_requeues", "setup"}


def slurm_options(sweep):
    """The [slurm] table, checked: unknown keys and wrong types are bad input."""
    sl = dict(sweep.slurm)
    unknown = set(sl) - SLURM_KEYS
    if unknown:
        raise SweepError(f"{sweep.path}: [slurm]: unknown key(s) {sorted(unknown)}; expected {sorted(SLURM_KEYS)}")
    for key, kind in (("throttle", int), ("signal_seconds", int), ("max_requeues", int), ("requeue", bool)):
        if key in sl and (not isinstance(sl[key], kind) or (kind is int and isinstance(sl[key], bool))):
            raise SweepError(f"{sweep.path}: [slurm] {key}: expected {'an integer' if kind is int else 'true or false'}"
                             f", got {sl[key]!r}")
        if kind is int and key in sl and sl[key] < 0:
            raise SweepError(f"{sweep.path}: [slurm] {key}: must be >= 0 (got {sl[key]})")
    for key in ("setup", "sbatch"):
        if key in sl and not (isinstance(sl[key], list) and all(isinstance(x, str) for x in sl[key])):
            raise SweepError(f"{sweep.path}: [slurm] {key}: expected a list of strings")
    if "nodes" in sl and not isinstance(sl["nodes"], (int, str)):
        raise SweepError(f"{sweep.path}: [slurm] nodes: expected an integer or a range such as \"1-4\"")
    return sl


def array_spec(indices, throttle=None):
    """--array value: "0-4" for a full range, "1,3" for some, with %throttle."""
    idx = sorted(indices)
    spec = f"{idx[0]}-{idx[-1]}" if idx == list(range(idx[0], idx[-1] + 1)) and len(idx) > 1 else ",".join(map(str, idx))
    return spec + (f"%{throttle}" if throttle else "")


def slurm_script(sweep, path, sweep_tool=None):
    sl = slurm_options(sweep)
    n = len(sweep.points)
    logs = sweep.out / "_slurm"
    logs.mkdir(parents=True, exist_ok=True)
    mpirun = sl.get("mpirun", sweep.mpirun)
    signal_s = sl.get("signal_seconds", 300)
    requeue = sl.get("requeue", True)
    lines = [
        "#!/bin/bash",
        f"# Slurm array of the sweep {sweep.name} ({sweep.path}): one task per point, each a",
        f"# run of that point on {sweep.ranks} rank(s) ({shlex.join(launch_command(mpirun, sweep.ranks))}). Written by",
        f"# tools/sweep --slurm; submit with",
        f"#   sbatch {path}",
        "# Resumable like the local queue: a task whose point is done exits at once, an interrupted",
        "# point continues from its checkpoint, so resubmitting the same script finishes the sweep",
        f"# (only the unfinished points: tools/sweep {sweep.path} --resubmit {path}).",
    ]
    if signal_s:
        lines += [f"# {signal_s} s before the time limit Slurm sends SIGTERM to the batch step (tools/sweep), which",
                  "# asks the run to checkpoint and stop; the run's exit status 3 marks the point interrupted"
                  + (" and" if requeue else "."),
                  ]
        if requeue:
            lines += [f"# the task requeues itself (at most {sl.get('max_requeues', 20)} times) to continue it."]
    lines += [
        "# Points sharing a geometry wait for its preparation (the first task of it runs it);",
        f"# to prepare beforehand: tools/sweep {sweep.path} --prepare",
    ]
    lines += sbatch_header(sl.get("job_name", "sbdem-" + sweep.name), sweep.ranks, f"{logs}/%A_%a.out",
                           array=array_spec(range(n), sl.get("throttle")), nodes=sl.get("nodes", 1),
                           partition=sl.get("partition"), account=sl.get("account"), time=sl.get("time"),
                           signal_seconds=signal_s, requeue=requeue, extra=sl.get("sbatch", []))
    lines += [
        "set -euo pipefail",
        *sl.get("setup", []),
        "points=(",
        *[f"  {shlex.quote(p.name)}" for p in sweep.points],
        ")",
        'name="${points[$SLURM_ARRAY_TASK_ID]}"',
        'echo "sbdem sweep task $SLURM_ARRAY_TASK_ID: point $name on $(hostname), job ${SLURM_JOB_ID:-?}'
        ' (restart ${SLURM_RESTART_COUNT:-0})"',
        "# exec: the batch step is tools/sweep itself, so the time limit's SIGTERM reaches it. Until",
        "# it installs its handler, SIGTERM is ignored: a job has its whole time limit ahead at this",
        "# point, so a SIGTERM now is no warning of it (Slurm 22.05 sent one to a requeued task as it",
        "# started); the run's --set output.wall_limit stops it in time should a warning be lost.",
        "trap '' TERM",
        "exec " + shlex.join((["/usr/bin/python3", str(sweep_tool)] if sweep_tool else sweep_command())
                             + [str(sweep.path), "--out", str(sweep.out),
                              "--ranks", str(sweep.ranks), "--sbdem", str(sweep.sbdem), "--mpirun", mpirun])
        + ' --point "$name"',
        "",
    ]
    write_text(path, "\n".join(lines))
    os.chmod(path, 0o755)


def resubmit(sweep, script, dry_run=False, retry_failed=False):
    """sbatch the script again for the points not done (and not running): interrupted and
    pending, and failed ones only with retry_failed (their tasks then get
    SBDEM_SWEEP_RETRY_FAILED=1). Returns the command (and runs it unless dry_run)."""
    sl = slurm_options(sweep)
    skip = ("done", "changed", "running") + (() if retry_failed else ("failed",))
    todo = [i for i, p in enumerate(sweep.points) if sweep.state(p)[0] not in skip]
    if not todo:
        return None
    cmd = ["sbatch", f"--array={array_spec(todo, sl.get('throttle'))}"]
    if retry_failed:
        cmd.append("--export=ALL,SBDEM_SWEEP_RETRY_FAILED=1")
    cmd.append(str(script))
    if not dry_run:
        subprocess.run(cmd, check=True)
    return cmd


# ---------------------------------------------------------------------------- status table

def status_table(sweep):
    keys = []
    for p in sweep.points:
        for k in p.own_keys:
            if k not in keys:
                keys.append(k)
    header = ["point", "state"] + [SHORT.get(k, k) for k in keys] + ["particles", "steps", "wall s", "note"]
    rows = []
    counts = Counter()
    for p in sweep.points:
        st, detail = sweep.state(p)
        counts[st] += 1
        j = read_json(p.dir / "run.json") if st in ("done", "changed") else None
        row = [p.name, st] + [fmt_value(p.overrides.get(k, "")) for k in keys]
        row += [str(j.get("particles", "")) if j else "", str(j.get("steps", "")) if j else "",
                f"{j.get('wall_seconds', 0):.0f}" if j else "", detail]
        rows.append(row)
    widths = [max(len(r[i]) for r in rows + [header]) for i in range(len(header))]
    out = ["  ".join(h.ljust(w) for h, w in zip(header, widths)).rstrip()]
    out += ["  ".join(c.ljust(w) for c, w in zip(r, widths)).rstrip() for r in rows]
    for g in sweep.groups:
        st = "done" if g.complete() else ("running" if g.lock.held_elsewhere() else
                                          ("failed" if g.failed() else "pending"))
        out.append(f"preparation {g.name}: {st} (points {', '.join(p.name for p in g.points)})")
    summary = ", ".join(f"{counts[s]} {s}" for s in ("done", "running", "failed", "interrupted", "pending", "changed")
                        if counts[s])
    out.append(f"{sweep.name}: {len(sweep.points)} points: {summary}  ({sweep.out})")
    if counts["interrupted"]:
        out.append("interrupted points continue from their checkpoints with --run, or under Slurm with "
                   f"--resubmit SCRIPT (sbatch of those array tasks)")
    if counts["failed"]:
        out.append("failed points are not run again by --run or --resubmit; add --retry-failed to run them afresh")
    return "\n".join(out), counts


# ---------------------------------------------------------------------------- command line

def main(argv=None):
    ap = argparse.ArgumentParser(prog="tools/sweep", formatter_class=argparse.RawDescriptionHelpFormatter,
                                 description="Sweeps of sbdem runs: one run directory per point. Without an action, "
                                             "the point directories are written and the table printed.",
                                 epilog=__doc__.split("\n", 1)[1])
    ap.add_argument("sweep_file")
    act = ap.add_mutually_exclusive_group()
    act.add_argument("--run", action="store_true", help="run the points locally, J at once (resumable)")
    act.add_argument("--slurm", metavar="FILE", help="write a Slurm array script (one task per point)")
    act.add_argument("--status", action="store_true", help="print the table of points and states")
    act.add_argument("--prepare", action="store_true", help="run only the shared preparations (locally)")
    act.add_argument("--point", metavar="NAME", help="run one point in the foreground (used by the Slurm tasks)")
    act.add_argument("--resubmit", metavar="FILE", help="sbatch the Slurm array script FILE again for the points "
                                                        "not done (interrupted, failed, pending)")
    ap.add_argument("--dry-run", action="store_true", help="with --resubmit: print the sbatch command only")
    ap.add_argument("--retry-failed", action="store_true",
                    help="with --run, --point or --resubmit: run the points that failed again, afresh (without it "
                         "a failed point is reported failed and left alone)")
    ap.add_argument("--jobs", "-j", type=int, help="runs at once (default: cores / ranks)")
    ap.add_argument("--ranks", "-r", type=int, help="MPI ranks per run (default: the sweep file's, else 1)")
    ap.add_argument("--out", help="output root (default: the sweep file's [sweep] out)")
    ap.add_argument("--sbdem", help="sbdem executable (default: $SBDEM_BIN, else build/sbdem)")
    ap.add_argument("--mpirun", help="MPI launcher (default: $SBDEM_MPIRUN, else tools/mpirun)")
    ap.add_argument("--oversubscribe", action="store_true", help="allow jobs x ranks above the cores")
    ap.add_argument("--progress-every", type=float, default=30.0, help="seconds between progress lines")
    a = ap.parse_args(argv)
    try:
        sw = Sweep(a.sweep_file, out=a.out, ranks=a.ranks, jobs=a.jobs, sbdem=a.sbdem, mpirun=a.mpirun)
        if a.status:  # reads the directories, writes nothing
            sw.plan_groups(read_only=True)
            text, counts = status_table(sw)
            print(text)
            return 0
        if (a.run or a.prepare) and sw.jobs * sw.ranks > sw.cores and not a.oversubscribe and a.jobs is None:
            capped = max(1, sw.cores // sw.ranks)
            print(f"[sweep] {sw.jobs} jobs x {sw.ranks} ranks exceed the {sw.cores} core(s) here: running {capped} "
                  f"at once", flush=True)
            sw.jobs = capped
        if (a.run or a.prepare) and sw.jobs * sw.ranks > sw.cores and not a.oversubscribe:
            raise SweepError(f"{sw.jobs} jobs x {sw.ranks} ranks = {sw.jobs * sw.ranks} exceeds the {sw.cores} "
                             f"core(s) here; lower --jobs or --ranks (or --oversubscribe)")
        if (a.run or a.prepare or a.point) and not sw.sbdem.exists():
            raise SweepError(f"sbdem executable {sw.sbdem} not found (build it with tools/setup, or give --sbdem)")
        if a.point:
            sw.plan_groups()
            return run_one(sw, a.point, retry_failed=a.retry_failed)
        if a.resubmit:
            sw.plan_groups(read_only=True)
            cmd = resubmit(sw, Path(a.resubmit).resolve(), dry_run=a.dry_run, retry_failed=a.retry_failed)
            print("[sweep] nothing to resubmit: every point is done, running" + ("" if a.retry_failed else " or failed")
                  if cmd is None
                  else ("[sweep] " + ("would run: " if a.dry_run else "ran: ") + shlex.join(cmd)))
            return 0
        sw.validate()  # every point's scene, before anything is written or run
        notes = sw.prepare_dirs()
        if a.slurm:
            slurm_script(sw, Path(a.slurm).resolve())
            print(f"[sweep] wrote {a.slurm}: {len(sw.points)} array tasks of {sw.ranks} rank(s); "
                  f"submit with: sbatch {a.slurm}")
            return 0
        if a.prepare:
            return Queue(sw, sw.jobs, progress_every=a.progress_every).run(prep_only=True)
        if a.run:
            return Queue(sw, sw.jobs, progress_every=a.progress_every, retry_failed=a.retry_failed).run()
        text, _ = status_table(sw)
        print(text)
        if any(notes.values()):
            print("note: points marked 'changed' keep their finished run; delete their directory to rerun them")
        print(f"[sweep] wrote {len(sw.points)} point directories under {sw.out}; run them with --run or --slurm FILE")
        return 0
    except SweepError as e:
        print(f"tools/sweep: error: {e}", file=sys.stderr)
        return EXIT_BAD_INPUT


if __name__ == "__main__":  # python3 -m sbdem_tools.sweep (what an installed Slurm task runs)
    sys.exit(main())
