#!/usr/bin/python3
"""Make a settled packing of the peers' split-bottom ring at any size with sbdem itself.

The bench packing of 37,000 spheres (../shared/bench/settled_N37000.data.gz) is a full ring
with radii 7.35 / 42.5 / 55 mm filled about 40 mm high. This script makes the same packing
for N particles: the ring's three radii scaled by sqrt(N / 37000) (same height, so about N
particles), the same radii (uniform 0.733 to 1.467 mm), density (2000 kg/m^3) and contact
law (k_n = 100 N/m, e = 0.45 for a mean pair, k_t = 2/7 k_n, eta_t = 2/7 eta_n, mu_p = 0.01,
dt = t_c / 50), from the peers' FCC column (bench/peers/gen.py, the lattice the peers settle),
settled by `sbdem run` between smooth walls (bottom plane z = 0, the inner and the outer
cylinder, all static) under gravity, and written as a LAMMPS data file in the peers' format
(atoms: id type diameter density x y z, then Velocities) so that LAMMPS, LIGGGHTS and sbdem
all run it.

Settling runs in chunks of --chunk seconds, each a `sbdem run --restart` of the last
checkpoint, until the mean kinetic energy per particle is below --ke-fraction m g d (m, d: a
mean particle's mass and diameter) or --max-time is reached. It is resumable: run it again
with the same --work and it goes on from the last checkpoint (sbdem checkpoints every
--checkpoint seconds of simulated time, and on SIGTERM/SIGINT). The settling is no timing run:
start it with `nice -n 10`.

    nice -n 10 bench/make_packing.py --n 1000000          # about an hour of 2 cores
    bench/make_packing.py --n 1000000 --export-only        # write the data file again

Output: --out (default bench/data/settled_N{N}.data.gz; bench/data/ is not committed).
Needs: build/sbdem (tools/setup), Debian's python3 with h5py and numpy.
"""
import argparse
import gzip
import json
import math
import os
import subprocess
import sys

import h5py
import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
N_REF = 37000
RMIN, RMAX, RHO = 0.733e-3, 1.467e-3, 2000.0
RMEAN = 0.5 * (RMIN + RMAX)
R_I, R_S, R_O = 7.35e-3, 42.5e-3, 55.0e-3
G = 9.81


def log(msg):
    print("make_packing: " + msg, flush=True)


def scene_text(init_data, scale, steps, checkpoint_s):
    """The settling scene: the FCC column between static smooth walls, the bench's law."""
    return f"""# written by bench/make_packing.py: settle the peers' FCC column (scale {scale:.6f})
[scene]
kind = "particles"

[material]
density = {RHO}
stiffness = 100.0
restitution = 0.45
friction = 0.01
tangential_stiffness_ratio = {2.0 / 7.0!r}
tangential_damping_ratio = {2.0 / 7.0!r}

[gravity]
g = {G}

[time]
dt_fraction = 50.0
steps = {steps}

[particles]
radius_mean = {RMEAN!r}
file = "{init_data}"

[[walls]]
kind = "plane"
point = [0.0, 0.0, 0.0]
normal = [0.0, 0.0, 1.0]

[[walls]]
kind = "cylinder"
radius = {R_I * scale!r}
side = "outside"

[[walls]]
kind = "cylinder"
radius = {R_O * scale!r}
side = "inside"

[output]
checkpoint_interval = {checkpoint_s}
"""


def dt_s():
    """dt = t_c / 50 of a mean pair (the scene's derivation, SPEC 2)."""
    m = 4.0 / 3.0 * math.pi * RMEAN ** 3 * RHO
    m_r = 0.5 * m
    lne = math.log(0.45)
    eta = -2.0 * lne * math.sqrt(m_r * 100.0 / (math.pi ** 2 + lne ** 2))
    tc = math.pi / math.sqrt(100.0 / m_r - (eta / (2.0 * m_r)) ** 2)
    return tc / 50.0


def ke_per_particle_ratio(run_json):
    """Mean kinetic energy per particle over m g d of a mean particle, from run.json."""
    r = json.load(open(run_json))
    e = r["energy"]["final"]
    ke = e["kinetic_translational_J"] + e["kinetic_rotational_J"]
    m = 4.0 / 3.0 * math.pi * RMEAN ** 3 * RHO
    return ke / r["particles"] / (m * G * 2.0 * RMEAN), r


def checkpoint_step(path):
    with h5py.File(path, "r") as f:
        return int(f["/run"].attrs["step"])


def export(checkpoint, out, scale):
    """The checkpoint's particles as a LAMMPS data file (the peers' compact format)."""
    with h5py.File(checkpoint, "r") as f:
        p = f["/particles"]
        ids = p["id"][...]
        order = np.argsort(ids)
        x = p["position"][...][order]
        v = p["velocity"][...][order]
        w = p["angular_velocity"][...][order]
        r = p["radius"][...][order]
        ids = ids[order]
        step = int(f["/run"].attrs["step"])
    n = len(ids)
    ro = R_O * scale
    ztop = max(0.085, float(x[:, 2].max()) + 2 * RMAX) + 2.0e-3
    tmp = out + ".tmp"
    os.makedirs(os.path.dirname(os.path.abspath(out)), exist_ok=True)
    with gzip.open(tmp, "wt", compresslevel=6) as f:
        f.write(f"settled split-bottom packing, N={n}, radii x{scale:.6f}, sbdem step {step} "
                "(bench/make_packing.py)\n\n")
        f.write(f"{n} atoms\n2 atom types\n\n")
        f.write(f"{-ro - 2.5e-3:.16e} {ro + 2.5e-3:.16e} xlo xhi\n")
        f.write(f"{-ro - 2.5e-3:.16e} {ro + 2.5e-3:.16e} ylo yhi\n")
        f.write(f"{-2.0e-3:.16e} {ztop:.16e} zlo zhi\n\nAtoms\n\n")
        lines = []
        for k in range(n):
            lines.append("%d 1 %.7e %.6g %.9e %.9e %.9e\n" % (ids[k] + 1, 2.0 * r[k], RHO,
                                                               x[k, 0], x[k, 1], x[k, 2]))
        f.write("".join(lines))
        f.write("\nVelocities\n\n")
        lines = []
        for k in range(n):
            lines.append("%d %.3e %.3e %.3e %.3e %.3e %.3e\n" % (ids[k] + 1, *v[k], *w[k]))
        f.write("".join(lines))
    os.replace(tmp, out)
    log(f"wrote {out}: {n} particles, z_max {x[:, 2].max():.4f} m, from step {step}")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--n", type=int, default=1000000, help="particles (default 1e6)")
    ap.add_argument("--work", default=None, help="work folder (default runs/packing_N{N})")
    ap.add_argument("--out", default=None, help="data file (default bench/data/settled_N{N}.data.gz)")
    ap.add_argument("--np", type=int, default=2, help="MPI ranks (default 2)")
    ap.add_argument("--sbdem", default=os.path.join(ROOT, "build", "sbdem"))
    ap.add_argument("--chunk", type=float, default=0.05, help="simulated s per chunk (0.05)")
    ap.add_argument("--min-time", type=float, default=0.3, help="settle at least this long, s")
    ap.add_argument("--max-time", type=float, default=1.5, help="settle at most this long, s")
    ap.add_argument("--ke-fraction", type=float, default=1e-5,
                    help="settled when the mean KE per particle < this * m g d (1e-5)")
    ap.add_argument("--checkpoint", type=float, default=0.01, help="checkpoint every, s")
    ap.add_argument("--export-only", action="store_true")
    a = ap.parse_args()
    scale = math.sqrt(a.n / N_REF)
    work = os.path.abspath(a.work or os.path.join(ROOT, "runs", f"packing_N{a.n}"))
    out = a.out or os.path.join(ROOT, "bench", "data", f"settled_N{a.n}.data.gz")
    init = os.path.join(work, "init")
    run = os.path.join(work, "settle")
    ckpt = os.path.join(run, "checkpoint.h5")
    os.makedirs(work, exist_ok=True)
    if a.export_only:
        export(ckpt, out, scale)
        return 0
    if not os.path.exists(os.path.join(init, "init.data")):
        log(f"FCC column of {a.n} particles, radii x{scale:.6f} (bench/peers/gen.py)")
        subprocess.run([sys.executable, os.path.join(ROOT, "bench", "peers", "gen.py"), init,
                        str(a.n), "12345", repr(scale)], check=True)
    dt = dt_s()
    chunk_steps = max(1, int(round(a.chunk / dt)))
    steps = checkpoint_step(ckpt) if os.path.exists(ckpt) else 0
    mpirun = [os.path.join(ROOT, "tools", "mpirun"), "-np", str(a.np)]
    while True:
        target = steps + chunk_steps
        scene = os.path.join(work, "settle.toml")
        with open(scene, "w") as f:
            f.write(scene_text(os.path.join(init, "init.data"), scale, target, a.checkpoint))
        cmd = mpirun + [a.sbdem, "run", scene, "--out", run, "--quiet"]
        if os.path.exists(ckpt):
            cmd += ["--restart", ckpt]
        log(f"steps {steps} -> {target} ({target * dt:.3f} s simulated): {' '.join(cmd)}")
        rc = subprocess.run(cmd).returncode
        if rc != 0:
            log(f"sbdem exited {rc}; run me again to go on from {ckpt}")
            return rc
        steps = checkpoint_step(ckpt)
        ratio, r = ke_per_particle_ratio(os.path.join(run, "run.json"))
        rate = r.get("particle_steps_per_second", float("nan"))
        log(f"t = {steps * dt:.3f} s: mean KE per particle {ratio:.3g} m g d "
            f"({rate:.3g} particle-steps/s)")
        t = steps * dt
        if (ratio < a.ke_fraction and t >= a.min_time) or t >= a.max_time:
            if ratio >= a.ke_fraction:
                log(f"not settled below {a.ke_fraction} m g d by {a.max_time} s: exported anyway")
            break
    export(ckpt, out, scale)
    return 0


if __name__ == "__main__":
    sys.exit(main())
