"""tools/sweep: parameter sweeps of sbdem runs (one run directory per point). This module is the
command line; the sweep is split by concern (issue 29) into sweep_file (the format below: points,
replicas, packing groups, point directories), sweep_runs (what a run directory says, launchers,
the lock), sweep_queue (the local queue of --run), sweep_slurm (--point, --slurm, --resubmit)
and sweep_status (--status); every name stays importable from here.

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
import shlex
import sys
from pathlib import Path

# The sweep by concern; every name stays importable from here (tools, tests).
from .sweep_runs import (  # noqa: F401
    EXIT_BAD_INPUT,
    EXIT_STOPPED,
    EXIT_STOPPED_AT_START,
    Lock,
    OUTPUT_FILES,
    SWEEP_LOG,
    SweepError,
    USR1_LAUNCHERS,
    _die_with_parent,
    attempt_started,
    describe_exit,
    fmt_duration,
    fmt_value,
    launch_command,
    launcher_name,
    now_iso,
    outcome,
    read_json,
    run_complete,
    run_failed,
    run_says,
    sanitize,
    stop_signal_for,
    stopped_resumably,
    tail,
    usable_cores,
    write_json,
    write_text)
from .sweep_file import (  # noqa: F401
    NAME_ORDER,
    Point,
    PrepGroup,
    SHAREABLE_KEYS,
    SHAREABLE_PHYSICS,
    SHAREABLE_PREFIXES,
    SHAREABLE_RULES,
    SHORT,
    Sweep,
    shareable_key,
    sweep_command)
from .sweep_queue import (  # noqa: F401
    Interrupted,
    Queue,
    Task,
    indent)
from .sweep_status import (  # noqa: F401
    status_table)
from .sweep_slurm import (  # noqa: F401
    Foreground,
    SLURM_KEYS,
    array_spec,
    requeue_this_task,
    resubmit,
    run_one,
    slurm_options,
    slurm_script,
    wall_limit_args)
from . import schema, tomlio  # noqa: F401
from .paths import TOOLS_DIR, default_mpirun, default_sbdem  # noqa: F401
from .slurm import parse_slurm_time, requeue_job, sbatch_header, slurm_seconds_left  # noqa: F401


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
