"""The local queue of `tools/sweep --run`: the preparations first, then the points, at most
--jobs runs at once, each resumed from its checkpoint when it stopped cleanly.
"""
from __future__ import annotations

import os
import shlex
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

from .sweep_runs import (
    EXIT_BAD_INPUT, EXIT_STOPPED, OUTPUT_FILES, SWEEP_LOG, _die_with_parent, describe_exit, fmt_duration,
    launch_command, now_iso, outcome, read_json, run_complete, run_failed, stop_signal_for, tail,
    write_json)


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
