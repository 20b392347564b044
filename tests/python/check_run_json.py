#!/usr/bin/python3
"""run.json provenance and `sbdem --version` (issue 17).

Usage: check_run_json.py RUN_DIR SBDEM [ARGV...]   (ARGV: the command line the run was given)

The keys of earlier versions are all still there (a contract: add, do not rename); build
(version, git describe, compiler, MPI and HDF5 libraries) agrees with `sbdem --version`;
invocation has the command line, host(s), user, Slurm job (null outside Slurm), ISO 8601
start and end; scene_as_run and scene_overrides; decomposition (requested, used);
phase_seconds_over_ranks with min <= avg <= max for every part of phase_seconds, max equal
to phase_seconds' (the slowest rank); resumable and exit_status of a completed run.
"""
import datetime as dt
import json
import os
import tomllib
import subprocess
import sys
from pathlib import Path
from checklist import check, summary


OLD_KEYS = ["sbdem_version", "scene_file", "scene", "ranks", "particles", "steps", "simulated_time_s",
            "wall_seconds", "particle_steps_per_second", "wall_seconds_per_simulated_second",
            "neighbor_rebuilds", "phase_seconds", "completed", "parameters", "energy", "errors",
            "contacts", "files"]


def main():
    run, sbdem, argv = Path(sys.argv[1]), sys.argv[2], sys.argv[3:]
    j = json.loads((run / "run.json").read_text())
    for k in OLD_KEYS:
        check(k in j, f"run.json still has {k}")
    b = j.get("build", {})
    for k in ("version", "git_describe", "compiler", "build_type", "mpi_library", "hdf5_library"):
        check(isinstance(b.get(k), str) and b[k], f"build.{k}")
    v = subprocess.run([sbdem, "--version"], capture_output=True, text=True, timeout=60)
    check(v.returncode == 0, f"sbdem --version exits 0 (got {v.returncode}: {v.stderr.strip()})")
    out = v.stdout
    check(out.startswith(f"sbdem {b.get('version')} (git {b.get('git_describe')})"),
          f"--version's first line names the version and git describe: {out.splitlines()[:1]}")
    for k in ("compiler", "mpi_library", "hdf5_library"):
        check(str(b.get(k)) in out, f"--version shows {k} as run.json does")
    inv = j.get("invocation", {})
    check(inv.get("command_line", [None])[1:] == argv[1:] and os.path.basename(inv["command_line"][0]) == "sbdem",
          f"invocation.command_line {inv.get('command_line')} is the command given")
    check(bool(inv.get("host")) and inv.get("host") in inv.get("hosts", []), "invocation.host(s)")
    check(bool(inv.get("user")), "invocation.user")
    check((inv.get("slurm") is None) == ("SLURM_JOB_ID" not in os.environ), "invocation.slurm null outside Slurm")
    t0 = dt.datetime.fromisoformat(inv["started"])
    t1 = dt.datetime.fromisoformat(inv["finished"])
    check(t0.tzinfo is not None and t0 <= t1, f"ISO start {inv['started']} <= end {inv['finished']}, with offset")
    try:  # the fully resolved scene: every key with its value, readable TOML
        resolved = tomllib.loads(j.get("scene_as_run", ""))
    except tomllib.TOMLDecodeError:
        resolved = {}
    check("scene" in resolved and "material" in resolved and "time" in resolved
          and isinstance(j.get("scene_overrides"), list), "scene_as_run and scene_overrides")
    sets = [argv[i + 1] for i, a in enumerate(argv[:-1]) if a == "--set"]
    check(j["scene_overrides"] == sets, f"scene_overrides {j['scene_overrides']} are the --set arguments {sets}")
    d = j.get("decomposition", {})
    check(d.get("requested") in ("auto", "sectors", "metis") and d.get("used") in ("sectors", "metis")
          and d.get("ranks") == j["ranks"], f"decomposition {d}")
    ps, pr = j["phase_seconds"], j.get("phase_seconds_over_ranks", {})
    for part, slowest in ps.items():
        if not isinstance(slowest, float):
            continue
        m = pr.get(part, {})
        check(m.get("min", 1e9) <= m.get("avg", -1) <= m.get("max", -2) and m.get("max") == slowest,
              f"phase_seconds_over_ranks.{part} {m} (slowest {slowest})")
    check(j.get("resumable") is False and j.get("exit_status") == 0 and j["completed"] is True, "a completed run")
    print(f"run.json: build {b.get('git_describe')} ({b.get('compiler')}; {b.get('mpi_library', '')[:20]}...; HDF5 "
          f"{b.get('hdf5_library')}), {inv.get('started')} .. {inv.get('finished')} on {inv.get('host')}, "
          f"decomposition {d.get('requested')} -> {d.get('used')}; sbdem --version agrees")
    return summary("check_run_json")


if __name__ == "__main__":
    sys.exit(main())
