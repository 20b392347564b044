"""tools/sbatch_run SCENE --out DIR: a Slurm batch script (DIR/job.sbatch) for one sbdem run
that survives its time limit; --submit also sbatches it.

The job, each time it starts (first submission or requeue):
- exits 0 at once when DIR/run.json says the run completed;
- runs `srun --mpi=pmix --ntasks=N sbdem run SCENE --out DIR [--set ...]`, or, when
  DIR/checkpoint.h5 exists, the same with `--restart DIR/checkpoint.h5` (the same scene and
  overrides): the run continues bit for bit, appending to DIR/log.txt, observables.h5 and
  particles.h5;
- gives sbdem `--set output.wall_limit=` the job's time left minus the margin, a backstop
  should the warning signal come late or not at all;
- `--signal=B:TERM@MARGIN`: Slurm's SIGTERM to the batch shell before the limit becomes
  SIGUSR1 to srun, which forwards it to the ranks (srun would kill the step on SIGTERM); sbdem
  checkpoints and exits 3. A SIGTERM while much more than the margin is left, or more than the
  margin within the first 15 s of a start, is no warning of the limit (Slurm 22.05 sends one to
  a requeued job as it starts at times; with a 1-minute limit, answered, it killed the ranks
  before sbdem had its handler) and is ignored;
- on exit 3 (stopped cleanly, resumable) or 4 (stopped while filling: start again) it requeues
  itself (`scontrol requeue`, at most --max-requeues times) and exits 0, so Slurm shows the
  job requeued rather than FAILED; any other status is the job's.
"""
from __future__ import annotations

import argparse
import os
import shlex
import subprocess
import sys
from pathlib import Path

from . import paths
from .slurm import sbatch_header
from .sweep_runs import launch_command

# The job's body after its variables; bash, run by Slurm's batch step.
BODY = r'''
seconds_left() {  # the job's time left (squeue %L) in seconds, or nothing
  local t
  t=$(squeue -h -j "${SLURM_JOB_ID:-0}" -o %L 2>/dev/null | head -n 1)
  [[ $t =~ ^(([0-9]+)-)?(([0-9]+):)?([0-9]+):([0-9]+)$ ]] || return 0
  echo $(( ((10#${BASH_REMATCH[2]:-0} * 24 + 10#${BASH_REMATCH[4]:-0}) * 60 \
            + 10#${BASH_REMATCH[5]}) * 60 + 10#${BASH_REMATCH[6]} ))
}
say() { echo "sbatch_run: $*"; }

if [[ -f $out/run.json ]] && grep -q '"completed": *true' "$out/run.json"; then
  say "$out/run.json says the run completed: nothing to do"
  exit 0
fi
args=(run "$scene" --out "$out")
if [[ -f $out/checkpoint.h5 ]]; then
  args=(run "$scene" --restart "$out/checkpoint.h5" --out "$out")
fi
args+=("${sets[@]}")
left=$(seconds_left)
if [[ -n $left ]] && (( left > margin )) && ! [[ " ${sets[*]} " == *" output.wall_limit="* ]]; then
  args+=(--set "output.wall_limit=$(( left - margin ))")
fi
say "job ${SLURM_JOB_ID:-?} (restart ${SLURM_RESTART_COUNT:-0}) on $(hostname): ${launch[*]} $sbdem ${args[*]}"

pid=""
interrupted=0
stop_run() {
  interrupted=1
  local now
  now=$(seconds_left)
  # Not the warning: far more than the margin left, or (a short limit) more than the margin
  # left within the first seconds of the start; output.wall_limit still stops the run in time.
  if [[ -n $now ]] && (( now > 2 * margin + 60 || (SECONDS < 15 && now > margin) )); then
    say "SIGTERM with ${now} s left, ${SECONDS} s into this start: not the time limit's warning, ignored"
    return
  fi
  say "SIGTERM: the time limit is near; asking the run to checkpoint and stop (SIGUSR1 to srun)"
  [[ -n $pid ]] && kill -USR1 "$pid" 2>/dev/null
}
trap stop_run TERM
"${launch[@]}" "$sbdem" "${args[@]}" &
pid=$!
while :; do
  interrupted=0
  wait "$pid"
  rc=$?
  (( interrupted )) || break  # a trap cut the wait short: wait again for the run's status
done
trap - TERM

case $rc in
  0) say "the run completed"; exit 0 ;;
  3 | 4)
    if [[ -z ${SLURM_JOB_ID:-} ]]; then
      say "the run stopped with status $rc; not a Slurm job: run this script again to continue"
      exit "$rc"
    fi
    if (( ${SLURM_RESTART_COUNT:-0} >= max_requeues )); then
      say "stopped with status $rc after ${SLURM_RESTART_COUNT:-0} requeues (at most $max_requeues): not again; sbatch $0 continues it"
      exit "$rc"
    fi
    if scontrol requeue "$SLURM_JOB_ID"; then
      say "stopped with status $rc: requeued job $SLURM_JOB_ID; it continues from $out/checkpoint.h5"
      exit 0
    fi
    say "scontrol requeue $SLURM_JOB_ID failed: sbatch $0 continues the run"
    exit "$rc" ;;
  *) say "the run failed with status $rc (see $out/log.txt and $out/run.json)"; exit "$rc" ;;
esac
'''


def default_sbdem():
    """This clone's build/sbdem, else sbdem on PATH (sbdem_tools.paths), as text."""
    found = paths.default_sbdem()
    return str(found) if found.exists() else "sbdem"


def job_script(a, out, scene):
    """The text of DIR/job.sbatch for the parsed arguments a."""
    launch = launch_command(a.mpirun, a.ranks)
    sets = [w for kv in a.set for w in ("--set", kv)]
    lines = [
        "#!/bin/bash",
        f"# One sbdem run of {scene} into {out} on {a.ranks} rank(s), written by tools/sbatch_run;",
        f"# submit with: sbatch {out / 'job.sbatch'}",
        f"# {a.signal_seconds} s before the time limit the run checkpoints and stops (exit 3), and the",
        f"# job requeues itself (at most {a.max_requeues} times) to continue from {out}/checkpoint.h5",
        "# until the run completes; one log.txt and observables.h5 continue across the restarts.",
    ]
    lines += sbatch_header(a.job_name or f"sbdem-{out.name}", a.ranks, f"{out}/slurm-%j.out",
                           nodes=a.nodes, partition=a.partition, account=a.account, time=a.time,
                           signal_seconds=a.signal_seconds, requeue=True, extra=a.sbatch)
    lines += ["set -uo pipefail", *a.setup,
              f"sbdem={shlex.quote(a.sbdem)}",
              f"scene={shlex.quote(str(scene))}",
              f"out={shlex.quote(str(out))}",
              f"sets=({shlex.join(sets)})",
              f"launch=({shlex.join(launch)})",
              f"margin={a.signal_seconds}",
              f"max_requeues={a.max_requeues}"]
    return "\n".join(lines) + "\n" + BODY


def main(argv=None):
    ap = argparse.ArgumentParser(prog="tools/sbatch_run", description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter,
                                 epilog=__doc__.split("\n\n", 1)[1])
    ap.add_argument("scene", help="the scene file (TOML)")
    ap.add_argument("--out", required=True, help="the run's output directory (job.sbatch goes there)")
    ap.add_argument("--ranks", type=int, default=2, help="MPI ranks (default 2)")
    ap.add_argument("--time", help="the job's time limit, HH:MM:SS (sbatch --time)")
    ap.add_argument("--partition")
    ap.add_argument("--account")
    ap.add_argument("--nodes", default="1", help="sbatch --nodes (default 1)")
    ap.add_argument("--job-name")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="a scene override, given to the run and to every restart (repeatable)")
    ap.add_argument("--sbdem", default=default_sbdem(), help="the sbdem binary (default: this clone's build/sbdem)")
    ap.add_argument("--mpirun", default="srun --mpi=pmix",
                    help="the launcher inside the job (default 'srun --mpi=pmix'; srun gets --ntasks=N)")
    ap.add_argument("--signal-seconds", type=int, default=120,
                    help="the warning before the time limit (--signal=B:TERM@S, default 120)")
    ap.add_argument("--max-requeues", type=int, default=20)
    ap.add_argument("--setup", action="append", default=[], metavar="LINE",
                    help="a shell line run first, e.g. 'module load openmpi' (repeatable)")
    ap.add_argument("--sbatch", action="append", default=[], metavar="OPTION",
                    help="an extra #SBATCH option, e.g. --mem-per-cpu=2G (repeatable)")
    ap.add_argument("--submit", action="store_true", help="sbatch the script once written")
    a = ap.parse_args(argv)
    scene = Path(a.scene).resolve()
    if not scene.is_file():
        print(f"tools/sbatch_run: {a.scene}: no such scene file", file=sys.stderr)
        return 2
    if a.ranks < 1 or a.signal_seconds < 0 or a.max_requeues < 0:
        print("tools/sbatch_run: --ranks must be >= 1, --signal-seconds and --max-requeues >= 0", file=sys.stderr)
        return 2
    a.sbdem = str(Path(a.sbdem).resolve()) if os.sep in a.sbdem else a.sbdem
    out = Path(a.out).resolve()
    out.mkdir(parents=True, exist_ok=True)
    path = out / "job.sbatch"
    path.write_text(job_script(a, out, scene))
    os.chmod(path, 0o755)
    print(f"tools/sbatch_run: wrote {path}")
    if not a.submit:
        print(f"submit with: sbatch {path}")
        return 0
    r = subprocess.run(["sbatch", str(path)])
    return r.returncode
