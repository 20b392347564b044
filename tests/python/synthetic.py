"""Synthetic run directories (fields.h5 + run.json) of a split-bottom cell, made from known laws,
for testing tools/rheology.py without running sbdem.

The flow: angular velocity omega(r, z) = Omega/2 (1 + erf((r - R_c(z))/W(z))) with the band
centre R_c moving inwards with height; shear rate gammadot = (r/2) |grad omega| (the e_dev of
a strain rate with only the r-theta and theta-z components); hydrostatic pressure
p = rho g nu0 (H - z); packing nu = nu_c + p*/a*; friction
mu = mu_r - (p*/p*_sigma)^beta1 + (mu_2 - mu_0)/(1 + I_0/I) - (mu_2 - mu_0)/(1 + I_0/I_ref)
(the quasi-static law, plus the inertial rise above I_ref); fabric F_dev = (mu - mu_iso)/b.
Noise of known sigma is added to tau, nu, F_dev and reported as their NAME_stderr.
The layout is that of SPEC section 7 (and sbdem's fields writer).
"""
from __future__ import annotations

import json
import math
from pathlib import Path

import h5py
import numpy as np
from scipy.special import erf

LAW = {"mu_r": 0.34, "p*_sigma": 0.5, "beta1": 0.5, "a*": 0.4, "nu_c": 0.585, "mu_iso": 0.04, "b": 2.5,
       "mu_0": 0.0, "mu_2": 0.35, "I_0": 0.3, "I_ref": 1e-3}


def write_surface(f, rng, omega, r_inner, r_outer, r_c, width, dr, noise=0.01):
    """/surface as sbdem writes it: omega(r) = Omega/2 (1 + erf((r - r_c)/width)) in radial bins
    dr wide, with the stated (and added) noise noise*Omega."""
    edges = np.arange(r_inner, r_outer + 1e-12, dr)
    r = 0.5 * (edges[1:] + edges[:-1])
    e = noise * omega * np.ones_like(r)
    s = f.create_group("surface")
    s["r"], s["r_edges"] = r, edges
    s["angular_velocity"] = 0.5 * omega * (1 + erf((r - r_c) / width)) + rng.normal(size=r.shape) * e
    s["angular_velocity_stderr"] = e
    s["angular_velocity_neff"] = 500.0 * np.ones_like(r)
    s["mass"] = 4e-4 * np.ones_like(r)
    s["valid"] = np.ones_like(r)


def write_run(directory, g=10.0, k_n=100.0, rotation_hz=0.1, seed=1, r_inner=0.010, r_split=0.040,
              r_outer=0.052, height=0.016, d=2.2e-3, rho=2000.0, noise=0.01, law=LAW, with_stderr=True,
              with_surface=False, surface_width=None, surface_dr=None, quenched=0.0, packing=None):
    """A run directory of the synthetic cell. noise: the time noise of tau (times p), stated as
    tau_stderr; quenched: a packing-to-packing part of tau (times p) that no stated error shows,
    drawn from seed like the noise (replicas: other seeds). run.json carries the scene as run
    (scene.seed = seed) and protocol.packing_source (packing: a prepared packing file, else its
    own fill), as sbdem writes them."""
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(seed)
    dr = dz = d
    r_edges = np.arange(r_inner, r_outer + 1e-12, dr)
    z_edges = np.arange(0.0, height + 4 * dz, dz)
    r = 0.5 * (r_edges[1:] + r_edges[:-1])
    z = 0.5 * (z_edges[1:] + z_edges[:-1])
    R, Z = np.meshgrid(r, z, indexing="ij")
    nr, nz = R.shape
    omega = 2 * math.pi * rotation_hz
    Rc = r_split - 0.6 * Z
    W = 1.2 * d + 0.15 * Z
    w = 0.5 * omega * (1 + erf((R - Rc) / W))
    dwdr = omega / (math.sqrt(math.pi) * W) * np.exp(-((R - Rc) / W) ** 2)
    dwdz = dwdr * (0.6 - (R - Rc) * 0.15 / W)  # d/dz of (R - Rc(z))/W(z), times W
    gammadot = 0.5 * R * np.hypot(dwdr, dwdz)
    valid = Z < height
    nu0 = 0.6
    p = rho * g * nu0 * np.clip(height - Z, 0.25 * dz, None)
    p_star = p * d / k_n
    I = gammadot * d / np.sqrt(p / rho)
    nu = law["nu_c"] + p_star / law["a*"]
    rise = lambda i: (law["mu_2"] - law["mu_0"]) / (1 + law["I_0"] / np.maximum(i, 1e-300))  # noqa: E731
    mu = law["mu_r"] - (p_star / law["p*_sigma"]) ** law["beta1"] + rise(I) - rise(law["I_ref"])
    fdev = (mu - law["mu_iso"]) / law["b"]
    tau = mu * p
    s_tau = noise * p
    s_nu = 0.1 * noise * np.ones_like(p)
    s_fdev = 0.3 * noise * np.ones_like(p)
    tau_n = tau + rng.normal(size=p.shape) * s_tau + rng.normal(size=p.shape) * quenched * p
    nu_n = nu + rng.normal(size=p.shape) * s_nu
    fdev_n = fdev + rng.normal(size=p.shape) * s_fdev
    mu_n = tau_n / p
    fields = {
        "nu": nu_n, "density": rho * nu_n, "n_particles": 10 * np.ones_like(p), "coordination": 4.5 * np.ones_like(p),
        "angular_velocity": w, "p": p, "p_kinetic": 1e-3 * p, "tau": tau_n, "mu": mu_n, "gammadot": gammadot,
        "I": I, "I_k": I * 30, "p_star": p_star, "F_v": 0.6 * np.ones_like(p), "F_dev": fdev_n,
        "contact_number_density": 1.8 * np.ones_like(p),
    }
    stderr = {"tau": s_tau, "mu": s_tau / p, "nu": s_nu, "F_dev": s_fdev, "p": 1e-3 * p, "p_star": 1e-3 * p_star,
              "gammadot": 0.02 * gammadot, "I": 0.02 * I, "angular_velocity": 0.01 * omega * np.ones_like(p)}
    vel = np.zeros((nr, nz, 3))
    vel[..., 1] = w * R
    stress = np.zeros((nr, nz, 3, 3))
    for i in range(3):
        stress[..., i, i] = p
    stress[..., 0, 1] = stress[..., 1, 0] = tau_n
    for a in list(fields.values()) + [vel, stress]:
        a[~valid] = 0.0
    with h5py.File(directory / "fields.h5", "w") as f:
        gr = f.create_group("grid")
        gr["r"], gr["z"], gr["r_edges"], gr["z_edges"] = r, z, r_edges, z_edges
        fl = f.create_group("fields")
        for k, v in fields.items():
            fl[k] = v
        fl["velocity"] = vel
        fl["stress"] = stress
        fl["fabric"] = stress / p.max()
        fl["strain_rate"] = np.zeros((nr, nz, 3, 3))
        if with_stderr:
            for k, v in stderr.items():
                a = v.copy()
                a[~valid] = 0.0
                fl[k + "_stderr"] = a
        fl["valid"] = valid.astype(np.uint8)
        f.attrs["n_samples"] = np.int64(200)
        f.attrs["window_start_s"], f.attrs["window_end_s"] = 1.0, 11.0
        if with_surface:
            write_surface(f, rng, omega, r_inner, r_outer, r_split - 0.6 * height,
                          surface_width or 1.2 * d + 0.15 * height, surface_dr or dr / 4, noise)
        f.attrs["diameter_mean_m"] = d
        f.attrs["density_kg_m3"] = rho
        f.attrs["stiffness_N_m"] = k_n
        f.attrs["scene"] = "synthetic"
    m = rho * math.pi / 6 * d ** 3
    run = {"sbdem_version": "synthetic", "particles": 3000, "steps": 100000, "wall_seconds": 10.0,
           "particle_steps_per_second": 3e7,
           "parameters": {"k_n_N_m": k_n, "gravity_m_s2": g, "omega_rad_s": omega, "kappa": m * g / (k_n * d),
                          "radius_mean_m": d / 2, "density_kg_m3": rho, "mass_mean_kg": m}}
    run["scene_as_run"] = (f"# The scene as run (synthetic)\n[scene]\nkind = \"split_bottom\"\nseed = {seed}\n"
                           f"[gravity]\ng = {float(g)!r}\n[material]\nstiffness = {float(k_n)!r}\n"
                           f"[geometry]\nr_inner = {r_inner!r}\nr_split = {r_split!r}\nr_outer = {r_outer!r}\n"
                           f"rotation_hz = {float(rotation_hz)!r}\n"
                           + (f"[preparation]\npacking = \"{packing}\"\n" if packing else ""))
    run["protocol"] = {"packing_source": packing or "filled and settled in this run", "shear_start_step": 0}
    with open(directory / "run.json", "w") as fh:
        json.dump(run, fh, indent=1)
    return {"mu_0global_expected": float(np.sum(tau[valid & (gammadot > 10 * rotation_hz)] * p[valid & (gammadot > 10 * rotation_hz)])
                                          / np.sum(p[valid & (gammadot > 10 * rotation_hz)] ** 2))}


def add_checksum(path, method="zlib CRC-32 over the numeric datasets (sorted paths), little-endian"):
    """Give a fields.h5 the root attributes checksum_crc32 and checksum_method, as sbdem's
    writer does (sbdem_tools.fields.fields_checksum is the definition)."""
    import sys
    sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "tools"))
    from sbdem_tools.fields import fields_checksum
    with h5py.File(path, "r+") as f:
        crc = fields_checksum(f)
        f.attrs["checksum_crc32"] = np.uint64(crc)
        f.attrs["checksum_method"] = method
    return crc


def flip_byte(path, dataset, index=0):
    """Corrupt a file on disk: flip the bits of one byte of a contiguous dataset's stored data."""
    with h5py.File(path, "r") as f:
        offset = f[dataset].id.get_offset()
    if offset is None:
        raise ValueError(f"{path}: {dataset} is not stored contiguously")
    with open(path, "r+b") as fh:
        fh.seek(offset + index)
        b = fh.read(1)
        fh.seek(offset + index)
        fh.write(bytes([b[0] ^ 0xFF]))
