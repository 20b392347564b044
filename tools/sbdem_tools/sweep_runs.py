"""What a run directory says (run.json, the attempts, a clean stop or a failure, an exit code
in words), the launcher of a run and the signal that stops it cleanly, the sweep's lock and
small helpers shared by the sweep file, the local queue, the Slurm tasks and the status table.
"""
from __future__ import annotations

import ctypes
import datetime as _dt
import errno
import fcntl
import json
import math
import os
import re
import shlex
import signal
import socket
from pathlib import Path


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
