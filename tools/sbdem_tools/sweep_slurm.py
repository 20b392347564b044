"""Slurm: one point of an array task in the foreground (--point, with its clean stop before the
time limit and the requeue), the array script (--slurm FILE) and --resubmit.
"""
from __future__ import annotations

import os
import shlex
import signal
import subprocess
import sys

from . import tomlio
from .slurm import requeue_job, sbatch_header, slurm_seconds_left
from .sweep_runs import (
    EXIT_BAD_INPUT, EXIT_STOPPED, SWEEP_LOG, SweepError, describe_exit, launch_command, run_complete,
    run_failed, tail, write_text)
from .sweep_file import sweep_command
from .sweep_queue import Task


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
