"""What the Slurm scripts of tools/sweep (an array, one task per point) and tools/sbatch_run
(one run) share: the #SBATCH header, the job's time left (squeue %L) and the self-requeue.

The time limit: `--signal=B:TERM@S` makes Slurm send SIGTERM to the batch step S seconds
before the limit; the batch step passes the stop on to the run as SIGUSR1 to srun (srun kills
the step at once on SIGTERM, and forwards SIGUSR1 to the ranks), sbdem checkpoints and exits
3, and the job requeues itself (`scontrol requeue $SLURM_JOB_ID`, with `--requeue`), so Slurm
shows it requeued, not FAILED, and the next start continues from the checkpoint.
"""
from __future__ import annotations

import re
import subprocess


def parse_slurm_time(text):
    """Seconds of a Slurm time ([days-]hours:minutes:seconds, or minutes:seconds); None for
    UNLIMITED, NOT_SET, INVALID or anything else."""
    m = re.fullmatch(r"(?:(\d+)-)?(?:(\d+):)?(\d+):(\d+)", text.strip())
    if not m:
        return None
    days, hours, minutes, seconds = (int(g) if g else 0 for g in m.groups())
    return ((days * 24 + hours) * 60 + minutes) * 60 + seconds


def slurm_seconds_left(job_id):
    """Seconds left before the time limit of a Slurm job (squeue %L), None if unknown."""
    try:
        r = subprocess.run(["squeue", "-h", "-j", str(job_id), "-o", "%L"], capture_output=True, text=True,
                           timeout=30)
    except (OSError, subprocess.TimeoutExpired):
        return None
    return parse_slurm_time(r.stdout.strip().splitlines()[0] if r.returncode == 0 and r.stdout.strip() else "")


def sbatch_header(job_name, ntasks, output, *, array=None, nodes=1, partition=None, account=None,
                  time=None, signal_seconds=0, requeue=True, extra=()):
    """The #SBATCH lines of a job: name, array (if any), nodes, tasks (one CPU each), its log
    (appended across requeues), partition, account, time limit, the time limit's warning
    signal to the batch step (B:TERM, signal_seconds before; 0: none), requeue, extra lines."""
    lines = [f"#SBATCH --job-name={job_name}"]
    if array is not None:
        lines.append(f"#SBATCH --array={array}")
    lines += [
        f"#SBATCH --nodes={nodes}",
        f"#SBATCH --ntasks={ntasks}",
        "#SBATCH --cpus-per-task=1",
        f"#SBATCH --output={output}",
        "#SBATCH --open-mode=append",
    ]
    for key, value in (("partition", partition), ("account", account), ("time", time)):
        if value is not None:
            lines.append(f"#SBATCH --{key}={value}")
    if signal_seconds:
        lines.append(f"#SBATCH --signal=B:TERM@{signal_seconds}")
    lines.append("#SBATCH --requeue" if requeue else "#SBATCH --no-requeue")
    lines += [f"#SBATCH {x}" for x in extra]
    return lines


def requeue_job(job_id):
    """scontrol requeue JOB: (True, "") or (False, what scontrol said)."""
    try:
        r = subprocess.run(["scontrol", "requeue", str(job_id)], capture_output=True, text=True, timeout=60)
    except (OSError, subprocess.TimeoutExpired) as e:
        return False, str(e)
    return r.returncode == 0, (r.stderr or r.stdout).strip()
