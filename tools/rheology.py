#!/usr/bin/python3
"""tools/rheology.py SWEEP_OUT_DIR [--out REPORT_DIR] [--mode quasistatic|rheology]

The analysis of SPEC section 6 over a sweep's runs (the point directories of tools/sweep, or
any folder of run directories, or one run directory): reads each run's fields.h5 and run.json,
selects the shear-band bins (valid, gammadot > gammadot_c with gammadot_c = 10 Omega/2pi in
the quasi-static analysis, Omega/2pi in the rheology one; fields.h5 marks a bin valid only where
every field means what its name says: at least 90 % of it bulk material, a mean diameter or more
beyond the glued shells and below the free surface; --nu-min, default 0, can leave out dilute
bins on top of that), fits the
laws with 1-sigma
parameter errors (tools/sbdem_tools/fits.py: weighted by the NAME_stderr fields, errors
scaled up by the reduced chi-square when the scatter exceeds the stated errors), and writes
to REPORT_DIR (default SWEEP_OUT_DIR/report_MODE):

  report.md       fitted parameters per run and across runs (value +- error, bins used);
                  fits that cannot be done are listed with the reason
  fits.json       the same, machine readable
  bins.csv        every selected bin (run, r, z, p, tau, mu, nu, gammadot, I, p_star, F_dev, ...)
  *.png           tau vs p coloured by gammadot; mu vs kappa and vs p* (log x); nu and F_dev vs
                  p*; mu vs F_dev; mu and F_dev vs I; maps/RUN.png: angular velocity,
                  gammadot, p and mu over (r, z) with the band's edge gammadot = gammadot_c

Which runs feed which fit:
  per run       tau = mu_0global p (through the origin); p* = a* (nu - nu_c); mu = mu_iso + b F_dev
  quasi-static  runs whose rotation rate is at most --qs-max-hz (default: the most common rate
                of the sweep, i.e. the quasi-static rows): mu_0global(kappa), mu(p*), p*(nu),
                F_dev(p*), mu(F_dev) over their pooled bins
  rheology      runs with the most common (g, k_n) (the rotation-rate rows; --all-runs: every
                run): mu(I), the log law below I*, F_dev(I) at fixed pressure (bins within a
                factor --fdev-p-window of the median p* of that set)
Replicas (runs of one point with other seeds: tools/sweep's replicas = N, or any runs whose
scene as run differs only in scene.seed, the packing file, output and parallel keys): combined
per bin into one ensemble (tools/sbdem_tools/fields.py Ensemble: the replicas' mean, the ensemble
error max(spread/sqrt(N), time error of the mean) below 10 replicas, the spread's alone from
10 on), which the fits and plots use in place of its replicas; the plots' error bars are the
ensemble errors (--error-bars time: the time errors), labelled. Runs of one point that sheared
the same packing (same scene.seed and fill, or one packing file) or hold the same data are
copies, not replicas: refused (exit 2) naming their directories.
Exit status: 0 when at least one run was analysed, 1 when none had usable fields, 2 on bad
arguments or inputs that cannot be analysed (a fields.h5 that fails its checksum, copies of one
run offered as replicas).
"""
from __future__ import annotations

import argparse
import csv
import json
import math
import re
import sys
import tomllib
from collections import Counter
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import matplotlib  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.colors import LogNorm, Normalize  # noqa: E402

from sbdem_tools import fits  # noqa: E402
from sbdem_tools.fields import FEW_REPLICAS, Ensemble, Run, fields_checksum, find_runs  # noqa: E402

CSV_COLUMNS = ["run", "r_m", "z_m", "p_Pa", "p_stderr", "tau_Pa", "tau_stderr", "mu", "mu_stderr", "nu",
               "nu_stderr", "gammadot_1_s", "I", "I_k", "p_star", "p_star_stderr", "F_dev", "F_dev_stderr",
               "angular_velocity_rad_s", "kappa", "g_m_s2", "k_n_N_m", "rotation_hz", "gammadot_c_1_s",
               "quasistatic_set", "rheology_set", "replicas"]


# ---------------------------------------------------------------------------- formatting

def pm(v, e):
    """value +- error with the error to 2 significant digits."""
    if v is None or not math.isfinite(v):
        return "-"
    if e is None or not math.isfinite(e) or e <= 0:
        return f"{v:.4g}"
    digits = max(0, 1 - int(math.floor(math.log10(e))))
    if abs(v) >= 1e4 or (abs(v) < 1e-3 and v != 0) or digits > 6:
        exp = int(math.floor(math.log10(abs(v)))) if v != 0 else int(math.floor(math.log10(e)))
        s = 10.0 ** exp
        d = max(0, 1 - int(math.floor(math.log10(e / s))))
        return f"({v / s:.{d}f} ± {e / s:.{d}f})e{exp}"
    return f"{v:.{digits}f} ± {e:.{digits}f}"


def g4(v):
    return "-" if v is None or not (isinstance(v, (int, float)) and math.isfinite(v)) else f"{v:.4g}"


# ---------------------------------------------------------------------------- data

class RunData:
    """A run's selected bins (1-D arrays) and its per-run fits."""

    def __init__(self, run: Run, mode, nu_min=0.0):
        self.run = run
        self.name = run.name
        self.gc = run.gammadot_c(mode)
        self.bins = {}
        self.fits = {}
        self.n = 0
        self.n_low_nu = 0   # shear-band bins left out for nu < nu_min
        self.replicas = getattr(run, "replicas", 1)  # > 1: an Ensemble of that many replicas
        self.replica_of = None  # the ensemble's name, for a replica combined into one
        self.note = ""
        if not run.ok:
            self.note = run.error
            return
        need = [n for n in ("p", "tau", "gammadot") if run.get(n) is None]
        if need:
            self.note = f"fields.h5 lacks {', '.join(need)}"
            return
        if not math.isfinite(self.gc):
            self.note = "no rotation rate in run.json (parameters.omega_rad_s)"
            return
        gd = run.get("gammadot")
        p = run.get("p")
        sel = run.valid & np.isfinite(gd) & (gd > self.gc) & np.isfinite(p) & (p > 0)
        nu = run.get("nu")
        if nu is not None and nu_min > 0:
            # a bin that is mostly empty (free surface) or mostly glued wall particles (the bottom
            # row) is no dense flow: its mu, nu and F_dev would dominate every fit
            low = sel & ~(np.isfinite(nu) & (nu >= nu_min))
            self.n_low_nu = int(low.sum())
            sel = sel & ~low
        self.mask = sel
        R, Z = np.meshgrid(run.r, run.z, indexing="ij")
        self.bins["r"], self.bins["z"] = R[sel], Z[sel]
        for name in ("p", "tau", "mu", "nu", "gammadot", "I", "I_k", "p_star", "F_dev", "angular_velocity"):
            a = run.get(name)
            self.bins[name] = a[sel] if a is not None else np.full(int(sel.sum()), np.nan)
            e = run.stderr(name)
            self.bins[name + "_stderr"] = e[sel] if e is not None else None
            t = run.time_stderr(name)
            self.bins[name + "_time_stderr"] = t[sel] if t is not None else None
        self.n = int(sel.sum())
        if self.n == 0:
            self.note = f"no bin with gammadot > {self.gc:.3g} 1/s" + \
                (f" and nu >= {nu_min:g} ({self.n_low_nu} below)" if self.n_low_nu else "")

    def col(self, name):
        return self.bins.get(name)

    def err(self, name):
        return self.bins.get(name + "_stderr")

    def fit(self):
        b = self
        self.fits["origin_line"] = fits.fit_origin_line(b.col("p"), b.col("tau"), b.err("tau")) if self.n else \
            fits.fit_origin_line([], [])
        if self.n:
            self.fits["packing"] = fits.fit_packing(b.col("nu"), b.col("p_star"), b.err("p_star"), b.err("nu"))
            self.fits["mu_fdev"] = fits.fit_mu_fdev(b.col("F_dev"), b.col("mu"), b.err("mu"), b.err("F_dev"))
        else:
            self.fits["packing"] = fits.fit_packing([], [])
            self.fits["mu_fdev"] = fits.fit_mu_fdev([], [])


def pooled(rds, name):
    parts = [rd.col(name) for rd in rds if rd.n]
    return np.concatenate(parts) if parts else np.array([])


def pooled_err(rds, name):
    if not rds or any(rd.n and rd.err(name) is None for rd in rds):
        return None
    parts = [rd.err(name) for rd in rds if rd.n]
    return np.concatenate(parts) if parts else None


def most_common(values):
    vals = [v for v in values if v is not None and math.isfinite(v)]
    if not vals:
        return None
    return Counter(round(v, 12) for v in vals).most_common(1)[0][0]


# ---------------------------------------------------------------------------- plots

def _save(fig, path, made):
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    made.append(path)


def _no_data(ax, text="no selected bins"):
    ax.text(0.5, 0.5, text, ha="center", va="center", transform=ax.transAxes)


def _logx_ok(x):
    x = np.asarray(x, dtype=float)
    return x.size and np.any(np.isfinite(x) & (x > 0))


def _colour_scatter(fig, ax, x, y, c, label, cmap, size=10):
    """Scatter coloured by c on a log scale (linear if c is not all positive, one colour if c
    has no finite value)."""
    c = np.asarray(c, dtype=float)
    fin = np.isfinite(c)
    if not fin.any():
        ax.scatter(x, y, s=size, color="C0")
        return
    if np.all(c[fin] > 0):
        norm = LogNorm(vmin=c[fin].min(), vmax=max(c[fin].max(), c[fin].min() * 1.0001))
    else:
        norm = Normalize(vmin=c[fin].min(), vmax=c[fin].max())
    if (~fin).any():
        ax.scatter(x[~fin], y[~fin], s=size, color="0.6")
    sc = ax.scatter(x[fin], y[fin], c=c[fin], s=size, cmap=cmap, norm=norm)
    fig.colorbar(sc, ax=ax, label=label)


def _error_bars(ax, units, xname, yname, bars, keep=None):
    """y error bars under the scatter of the units' bins, labelled by their kind: an ensemble's
    ensemble error over its N replicas (bars "ensemble", the default: the error that covers the
    packing-to-packing spread) or the time error of its mean (bars "time"); a single run's time
    error. keep(x, y): which bins the plot shows."""
    seen = set()
    for rd in units:
        x, y = rd.col(xname), rd.col(yname)
        if rd.replicas > 1 and bars == "ensemble":
            e, label = rd.err(yname), f"error bars: ensemble error over {rd.replicas} replicas"
        elif rd.replicas > 1:
            e, label = rd.bins.get(yname + "_time_stderr"), f"error bars: time error ({rd.replicas} replicas' mean)"
        else:
            e, label = rd.err(yname), "error bars: time error (one run)"
        if e is None or x is None or y is None:
            continue
        m = np.isfinite(x) & np.isfinite(y) & np.isfinite(e)
        if keep is not None:
            m &= keep(x, y)
        if m.any():
            ax.errorbar(x[m], y[m], yerr=e[m], fmt="none", elinewidth=0.7, alpha=0.6, zorder=1,
                        ecolor="k" if rd.replicas > 1 else "0.6", label=None if label in seen else label)
            seen.add(label)


def _placeholder(path, made, why):
    fig, ax = plt.subplots(figsize=(6, 4.5))
    _no_data(ax, f"plot failed: {why}"[:120])
    _save(fig, path, made)


def plot_all(out, rds, qs, rh, across, mode, made, notes, bars="ensemble"):
    """Every plot of SPEC 6 (rds: the units of the fits, an ensemble in place of its replicas);
    a plot that fails is replaced by a placeholder and noted."""
    used = [rd for rd in rds if rd.n]
    qs_used = [rd for rd in qs if rd.n]
    rh_used = [rd for rd in rh if rd.n]

    def tau_vs_p(fig, ax):
        if not used:
            return _no_data(ax)
        p, tau, gd = pooled(used, "p"), pooled(used, "tau"), pooled(used, "gammadot")
        _error_bars(ax, used, "p", "tau", bars)
        _colour_scatter(fig, ax, p, tau, gd, "gammadot [1/s]", "viridis", 12)
        for rd in used:
            f = rd.fits.get("origin_line")
            if f and f.ok:
                pmax = np.nanmax(rd.col("p"))
                ax.plot([0, pmax], [0, f.value("mu_0global") * pmax], lw=0.6, color="0.5", alpha=0.7)
        ax.set_xlim(left=0)
        ax.set_ylim(bottom=0)
        ax.set_xlabel("p [Pa]")
        ax.set_ylabel("tau [Pa]")
        ax.set_title("shear band bins; lines: tau = mu_0global p per run", fontsize=9)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=7)

    def mu_vs_kappa(fig, ax):
        pts = [(rd.run.kappa, rd.fits["origin_line"].value("mu_0global"), rd.fits["origin_line"].error("mu_0global"),
                rd in qs, rd.replicas > 1) for rd in used if rd.fits["origin_line"].ok and np.isfinite(rd.run.kappa)]
        ax.set_xlabel("kappa = m g / (k_n d)")
        ax.set_ylabel("mu_0global")
        if not pts:
            return _no_data(ax, "no per-run fit")
        for inset, style in ((True, dict(fmt="o", color="C0", label="quasi-static runs")),
                             (False, dict(fmt="o", mfc="none", color="C3", label="other runs (not fitted)"))):
            for ens in (False, True):
                sub = [t for t in pts if t[3] == inset and t[4] == ens]
                if not sub:
                    continue
                st = dict(style, fmt="s") if ens else style
                lab = st["label"] + (" (ensembles: fit error from the ensemble errors)" if ens else "")
                ax.errorbar([t[0] for t in sub], [t[1] for t in sub], yerr=[t[2] for t in sub], capsize=3,
                            **dict(st, label=lab))
        f = across.get("mu_kappa")
        ks = [t[0] for t in pts if t[0] > 0]
        if f is not None and f.ok and ks:
            k = np.geomspace(min(ks) / 2, max(ks) * 2, 200)
            ax.plot(k, f.model(k), "k-", lw=1, label="mu_r - (kappa/kappa_0)^alpha")
        if _logx_ok(ks):
            ax.set_xscale("log")
        ax.legend(fontsize=8)

    kap = np.concatenate([np.full(rd.n, rd.run.kappa) for rd in qs_used]) if qs_used else np.array([])

    def scatter_vs(xname, yname, fit, xlabel, ylabel, logx, transform=None):
        def draw(fig, ax):
            ax.set_xlabel(xlabel)
            ax.set_ylabel(ylabel)
            ax.set_title("quasi-static runs, shear band bins", fontsize=9)
            x, y = pooled(qs_used, xname), pooled(qs_used, yname)
            m = np.isfinite(x) & np.isfinite(y) & ((x > 0) if logx else True)
            if not m.any():
                return _no_data(ax)
            _error_bars(ax, qs_used, xname, yname, bars, (lambda xx, yy: xx > 0) if logx else None)
            _colour_scatter(fig, ax, x[m], y[m], kap[m], "kappa", "plasma")
            if fit is not None and fit.ok:
                lo, hi = x[m].min(), x[m].max()
                xx = np.geomspace(lo, hi, 200) if logx else np.linspace(lo, hi, 200)
                yy = transform(xx, fit) if transform else fit.model(xx)
                ax.plot(xx, yy, "k-", lw=1.2, label=fit.formula)
            if ax.get_legend_handles_labels()[0]:
                ax.legend(fontsize=7)
            if logx:
                ax.set_xscale("log")
        return draw

    hz = np.concatenate([np.full(rd.n, rd.run.rotation_hz) for rd in rh_used]) if rh_used else np.array([])

    def vs_I(yname, fkeys, ylabel):
        def draw(fig, ax):
            ax.set_xlabel("I = gammadot d / sqrt(p / rho)")
            ax.set_ylabel(ylabel)
            title = "rheology runs, shear band bins"
            if fkeys[0] == "fdev_I" and "fdev_I_window" in across:
                title = f"F_dev at fixed pressure: p* in {across['fdev_I_window']}"
            ax.set_title(title, fontsize=9)
            x, y = pooled(rh_used, "I"), pooled(rh_used, yname)
            m = np.isfinite(x) & np.isfinite(y) & (x > 0)
            if not m.any():
                return _no_data(ax)
            _error_bars(ax, rh_used, "I", yname, bars, lambda xx, yy: xx > 0)
            _colour_scatter(fig, ax, x[m], y[m], hz[m], "Omega/2pi [1/s]", "cividis")
            for k, style in zip(fkeys, ("k-", "r--")):
                f = across.get(k)
                if f is None or not f.ok:
                    continue
                lo = x[m].min()
                hi = min(f.value("I*"), x[m].max()) if k == "mu_log" else x[m].max()
                if hi > lo:
                    xx = np.geomspace(lo, hi, 200)
                    ax.plot(xx, f.model(xx), style, lw=1.2, label=f.formula)
            ax.set_xscale("log")
            if ax.get_legend_handles_labels()[0]:
                ax.legend(fontsize=8)
        return draw

    plots = [
        ("tau_vs_p.png", tau_vs_p),
        ("mu_vs_kappa.png", mu_vs_kappa),
        ("mu_vs_pstar.png", scatter_vs("p_star", "mu", across.get("mu_pstar"), "p* = p d / k_n", "mu = tau / p", True)),
        # packing: p* = a* (nu - nu_c) drawn as nu = nu_c + p*/a*
        ("nu_vs_pstar.png", scatter_vs("p_star", "nu", across.get("packing"), "p* = p d / k_n", "nu", True,
                                       transform=lambda ps, f: f.value("nu_c") + ps / f.value("a*"))),
        ("fdev_vs_pstar.png", scatter_vs("p_star", "F_dev", across.get("fdev_pstar"), "p* = p d / k_n", "F_dev", True)),
        ("mu_vs_fdev.png", scatter_vs("F_dev", "mu", across.get("mu_fdev"), "F_dev", "mu", False)),
        ("mu_vs_I.png", vs_I("mu", ("mu_I", "mu_log"), "mu")),
        ("fdev_vs_I.png", vs_I("F_dev", ("fdev_I",), "F_dev")),
    ]
    for name, draw in plots:
        fig, ax = plt.subplots(figsize=(6, 4.5))
        try:
            draw(fig, ax)
            _save(fig, out / name, made)
        except Exception as e:  # a plot must never cost the report
            plt.close(fig)
            notes.append(f"{name}: plot failed ({type(e).__name__}: {e})")
            _placeholder(out / name, made, str(e))


def plot_map(path, rd, made):
    run = rd.run
    fig, axes = plt.subplots(2, 2, figsize=(10, 6.5), sharex=True, sharey=True)
    re_, ze_ = run.r_edges * 1e3, run.z_edges * 1e3
    gd = run.get("gammadot")
    R, Z = np.meshgrid(run.r * 1e3, run.z * 1e3, indexing="ij")
    panels = [("angular_velocity", "angular velocity / Omega", None), ("gammadot", "gammadot [1/s]", "log"),
              ("p", "p [Pa]", None), ("mu", "mu = tau/p", None)]
    for ax, (name, label, scale) in zip(axes.ravel(), panels):
        a = run.get(name)
        if a is None:
            _no_data(ax, f"no {name}")
            continue
        if name == "angular_velocity" and math.isfinite(run.omega) and run.omega != 0:
            a = a / run.omega
        a = np.ma.masked_invalid(a)
        kw = {}
        if scale == "log":
            pos = a[a > 0] if a.count() else a
            if np.ma.count(pos):
                kw["norm"] = LogNorm(vmin=max(pos.min(), pos.max() * 1e-4), vmax=pos.max())
                a = np.ma.masked_where(~(a > 0), a)
        if a.count() == 0:
            _no_data(ax, f"{name}: no valid bin")
            continue
        im = ax.pcolormesh(re_, ze_, a.T, shading="flat", cmap="viridis", **kw)
        fig.colorbar(im, ax=ax, label=label)
        if gd is not None and np.isfinite(gd).sum() > 3 and len(run.r) > 1 and len(run.z) > 1:
            try:
                ax.contour(R, Z, np.ma.masked_invalid(gd), levels=[rd.gc], colors="r", linewidths=1.2)
            except (ValueError, TypeError):
                pass
        ax.set_title(label, fontsize=9)
    for ax in axes[1]:
        ax.set_xlabel("r [mm]")
    for ax in axes[:, 0]:
        ax.set_ylabel("z [mm]")
    fig.suptitle(f"{rd.name}: g {g4(run.g)}, k_n {g4(run.k_n)}, Omega/2pi {g4(run.rotation_hz)} 1/s; "
                 f"red: gammadot = {rd.gc:.3g} 1/s (band edge)", fontsize=10)
    _save(fig, path, made)


# ---------------------------------------------------------------------------- report

def fit_rows(f):
    if not f.ok:
        return f"not done: {f.message}"
    text = "; ".join(f"{k} = {pm(v, e)}" for k, v, e in zip(f.names, f.values, f.errors))
    weak = f.weak()
    if weak:
        text += f" — **weakly constrained** ({', '.join(weak)}: error larger than the value)"
    return text


def write_report(out, root, mode, rds, qs, rh, across, notes, made, args):
    L = []
    L.append(f"# Rheology report ({mode})")
    L.append("")
    L.append(f"Runs from `{root}`. Shear-band selection: valid bins with gammadot > gammadot_c, "
             f"gammadot_c = {'10 ' if mode == 'quasistatic' else ''}Omega/2pi, and nu >= {args.nu_min:g} "
             f"(fields.h5's valid flag leaves out the bins at the glued walls and the free surface; "
             f"bins left out for nu < {args.nu_min:g}: in fast "
             f"runs also dilute flowing bins: {sum(rd.n_low_nu for rd in rds)}; per run in the column 'low ν'; "
             f"--nu-min 0 keeps them).")
    L.append("Errors are 1 sigma: weighted by the fields' NAME_stderr where present, and scaled up by "
             "sqrt(chi2_red) when the scatter between bins exceeds their stated errors; errors of x "
             "(p, p*, F_dev, I) are not propagated.")
    L.append("")
    L.append("## Runs")
    L.append("")
    L.append("| run | g [m/s²] | k_n [N/m] | Ω/2π [1/s] | κ | γ̇_c [1/s] | bins | low ν | I (median) | μ_0global | "
             "χ²_red | a* | ν_c | μ_iso | b | sets |")
    L.append("|" + "---|" * 16)
    for rd in rds:
        run = rd.run
        if not rd.n:
            L.append(f"| {rd.name} | {g4(run.g)} | {g4(run.k_n)} | {g4(run.rotation_hz)} | {g4(run.kappa)} | "
                     f"{g4(rd.gc)} | 0 | {rd.n_low_nu} | - | {rd.note or 'not analysed'} | | | | | | |")
            continue
        o, pk, mf = rd.fits["origin_line"], rd.fits["packing"], rd.fits["mu_fdev"]
        I = rd.col("I")
        Imed = float(np.nanmedian(I)) if np.isfinite(I).any() else math.nan
        sets = ",".join(s for s, c in (("qs", rd in qs), ("rh", rd in rh)) if c) or "-"
        if rd.replica_of is not None:
            sets = f"replica of {rd.replica_of}"
        elif rd.replicas > 1:
            sets += f"; ensemble of {rd.replicas} replicas"
        L.append(f"| {rd.name} | {g4(run.g)} | {g4(run.k_n)} | {g4(run.rotation_hz)} | {g4(run.kappa)} | "
                 f"{g4(rd.gc)} | {rd.n} | {rd.n_low_nu} | {g4(Imed)} | "
                 f"{pm(o.value('mu_0global'), o.error('mu_0global')) if o.ok else 'n/a: ' + o.message} | "
                 f"{g4(o.chi2_red)} | "
                 f"{pm(pk.value('a*'), pk.error('a*')) if pk.ok else 'n/a'} | "
                 f"{pm(pk.value('nu_c'), pk.error('nu_c')) if pk.ok else 'n/a'} | "
                 f"{pm(mf.value('mu_iso'), mf.error('mu_iso')) if mf.ok else 'n/a'} | "
                 f"{pm(mf.value('b'), mf.error('b')) if mf.ok else 'n/a'} | {sets} |")
    L.append("")
    L.append("Per-run fits: tau = mu_0global p through the origin; p* = a* (nu - nu_c); mu = mu_iso + b F_dev. "
             "A per-run fit that could not be done is marked n/a (see fits.json for the reason). "
             "Sets: qs = quasi-static set, rh = rheology set (below).")
    L.append("")
    L.append("## Across runs")
    L.append("")
    L.append(f"Quasi-static set ({len(qs)} runs, Ω/2π ≤ {g4(across.get('qs_max_hz'))} 1/s): "
             + (", ".join(rd.name for rd in qs) or "none"))
    L.append("")
    L.append(f"Rheology set ({len(rh)} runs{', all runs' if args.all_runs else ', the most common (g, k_n)'}): "
             + (", ".join(rd.name for rd in rh) or "none"))
    L.append("")
    L.append("| law | fit | bins or runs | χ²_red | parameters |")
    L.append("|---|---|---|---|---|")
    order = ["mu_kappa", "mu_pstar", "packing", "fdev_pstar", "mu_fdev", "mu_I", "mu_log", "fdev_I"]
    for k in order:
        f = across.get(k)
        if f is None:
            continue
        L.append(f"| {k} | {f.formula} | {f.n} | {g4(f.chi2_red) if f.ok else '-'} | "
                 f"{fit_rows(f)}{(' (' + f.message + ')') if f.ok and f.message else ''} |")
    L.append("")
    if "mu_log" in across and across["mu_log"].ok:
        L.append(f"The log law uses mu_0 = {g4(across['mu_log'].extra.get('mu_0_fixed'))} from the saturating "
                 f"mu(I) fit (held fixed) and the bins with I < I*.")
        L.append("")
    if "fdev_I_window" in across:
        L.append(f"F_dev(I) at fixed pressure: bins with p* in {across['fdev_I_window']}.")
        L.append("")
    ens = across.get("ensembles") or []
    if ens:
        L.append("## Seeds of one point (replicas)")
        L.append("")
        L.append("Points run with several seeds (other packings) are combined into one ensemble per point, "
                 "which the fits above use in place of its replicas: " + ERROR_RULE + ". The plots' error bars "
                 "are these ensemble errors (--error-bars time: the time errors). Below, the mean of the "
                 "replicas' own mu_0global with the ensemble error (their spread / sqrt(n)) beside the time "
                 "error (the runs' own errors combined), and the ensemble's fit: an ensemble error well above "
                 "the time error is quenched disorder that no single run's time average can show.")
        L.append("")
        L.append("| point | g [m/s²] | k_n [N/m] | Ω/2π [1/s] | seeds | μ_0global (mean) | ensemble error | "
                 "time error | μ_0global (ensemble fit) |")
        L.append("|---|---|---|---|---|---|---|---|---|")
        for e in ens:
            L.append(f"| {e['name']} | {g4(e['g'])} | {g4(e['k_n'])} | {g4(e['rotation_hz'])} | {len(e['runs'])} | "
                     f"{g4(e['mu_0global_mean'])} | {g4(e['mu_0global_ensemble_error'])} | "
                     f"{g4(e['mu_0global_time_error'])} | "
                     f"{pm(e['mu_0global_ensemble_fit'], e['mu_0global_ensemble_fit_error'])} |")
        L.append("")
    if notes:
        L.append("## Notes")
        L.append("")
        for n in notes:
            L.append(f"- {n}")
        L.append("")
    L.append("## Plots")
    L.append("")
    for p in made:
        rel = p.relative_to(out)
        L.append(f"- [{rel}]({rel})")
    L.append("")
    L.append("Files: `bins.csv` (every selected bin), `fits.json` (all fits, machine readable).")
    (out / "report.md").write_text("\n".join(L) + "\n")


def write_csv(path, rds, qs, rh):
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(CSV_COLUMNS)
        for rd in rds:
            if not rd.n:
                continue
            run = rd.run
            cols = {
                "r_m": rd.col("r"), "z_m": rd.col("z"), "p_Pa": rd.col("p"), "p_stderr": rd.err("p"),
                "tau_Pa": rd.col("tau"), "tau_stderr": rd.err("tau"), "mu": rd.col("mu"), "mu_stderr": rd.err("mu"),
                "nu": rd.col("nu"), "nu_stderr": rd.err("nu"), "gammadot_1_s": rd.col("gammadot"), "I": rd.col("I"),
                "I_k": rd.col("I_k"), "p_star": rd.col("p_star"), "p_star_stderr": rd.err("p_star"),
                "F_dev": rd.col("F_dev"), "F_dev_stderr": rd.err("F_dev"),
                "angular_velocity_rad_s": rd.col("angular_velocity"),
            }
            const = {"run": rd.name, "kappa": run.kappa, "g_m_s2": run.g, "k_n_N_m": run.k_n,
                     "rotation_hz": run.rotation_hz, "gammadot_c_1_s": rd.gc, "quasistatic_set": int(rd in qs),
                     "rheology_set": int(rd in rh), "replicas": rd.replicas}
            for i in range(rd.n):
                row = []
                for c in CSV_COLUMNS:
                    if c in const:
                        v = const[c]
                    else:
                        a = cols[c]
                        v = a[i] if a is not None else ""
                    row.append(f"{v:.10g}" if isinstance(v, (float, np.floating)) else v)
                w.writerow(row)


# ---------------------------------------------------------------------------- main

class InputError(Exception):
    """Inputs that cannot be analysed honestly (a corrupt fields.h5, copies of one run):
    exit 2 with this message."""


def analyse(root, out, mode, args):
    notes = []
    rds, ens, pairs = load_units(root, mode, args, notes)
    units = [rd for rd in rds if rd.replica_of is None] + ens  # an ensemble in place of its replicas
    used = [rd for rd in units if rd.n]
    qs, rh, across = fit_across(used, args)
    if not used:
        notes.append("no run had selected bins: every fit is reported as not done")
    # outputs
    out.mkdir(parents=True, exist_ok=True)
    (out / "maps").mkdir(exist_ok=True)
    made = []
    plot_all(out, units, qs, rh, across, mode, made, notes, bars=args.error_bars)
    for rd in rds + ens:
        if rd.run.ok and rd.run.get("gammadot") is not None:
            try:
                plot_map(out / "maps" / f"{rd.name}.png", rd, made)
            except Exception as e:  # a broken map must not lose the report
                notes.append(f"{rd.name}: map not drawn: {e}")
                plt.close("all")
    write_csv(out / "bins.csv", units, qs, rh)
    across["ensembles"] = ensembles(pairs)
    fj = {"root": str(root), "mode": mode, "qs_max_hz": qs_max_of(across), "nu_min": args.nu_min,
          "error_rule": ERROR_RULE,
          "runs": {rd.name: run_entry(rd, qs, rh) for rd in rds + ens},
          "across": {k: (v.as_dict() if isinstance(v, fits.FitResult) else v) for k, v in across.items()}}
    (out / "fits.json").write_text(json.dumps(_finite(fj), indent=1) + "\n")
    write_report(out, root, mode, rds + ens, qs, rh, across, notes, made, args)
    return rds + ens, across, made


ERROR_RULE = (f"replicas of a point (other seeds, other packings) are combined per bin: the mean, and the "
              f"ensemble error max(s, t) with s = std(x, ddof=1)/sqrt(N) the spread of the N replicas and "
              f"t = sqrt(sum e_i^2)/N the time error of the mean (e_i the replicas' own errors) for "
              f"N < {FEW_REPLICAS}, s from {FEW_REPLICAS} replicas on; the fits over such a point use the "
              f"ensemble errors")


def qs_max_of(across):
    return across.get("qs_max_hz")


def run_entry(rd, qs, rh):
    run = rd.run
    e = {"g": run.g, "k_n": run.k_n, "rotation_hz": run.rotation_hz, "kappa": run.kappa, "gammadot_c": rd.gc,
         "bins": rd.n, "bins_low_nu": rd.n_low_nu, "note": rd.note, "quasistatic_set": rd in qs,
         "rheology_set": rd in rh, "in_fits": rd.replica_of is None,
         "fits": {k: f.as_dict() for k, f in rd.fits.items()}}
    if rd.replicas > 1:
        e["replicas"] = rd.replicas
        e["members"] = [m.name for m in run.members]
    if rd.replica_of is not None:
        e["replica_of"] = rd.replica_of
    return e


def load_units(root, mode, args, notes):
    """The runs of root as RunData, and their replica groups combined: (every run, the
    ensembles, [(ensemble, its members)]). Copies of one run, or a corrupt fields.h5, are an
    InputError."""
    runs = [Run(d) for d in find_runs(root)]
    corrupt = [r.error for r in runs if r.corrupt]
    if corrupt:
        raise InputError("\n".join(corrupt))
    rds = [RunData(r, mode, args.nu_min) for r in runs]
    by_run = {id(rd.run): rd for rd in rds}
    ens, pairs, names = [], [], {r.name for r in runs}
    for members in replica_groups(runs):
        refuse_duplicates(members)
        name = ensemble_name(members, names)
        names.add(name)
        e = RunData(Ensemble(name, members), mode, args.nu_min)
        ens.append(e)
        pairs.append((e, [by_run[id(m)] for m in members]))
        for m in members:
            by_run[id(m)].replica_of = name
    for rd in rds + ens:
        if rd.n:
            rd.fit()
        elif rd.note:
            notes.append(f"{rd.name}: {rd.note}")
    return rds, ens, pairs


def fit_across(used, args):
    """The quasi-static and rheology sets of the units used, and the across-run fits."""
    qs_max = args.qs_max_hz if args.qs_max_hz is not None else most_common([rd.run.rotation_hz for rd in used])
    qs = [rd for rd in used if qs_max is not None and rd.run.rotation_hz <= qs_max * (1 + 1e-9)]
    if args.all_runs:
        rh = list(used)
    else:
        combo = Counter((round(rd.run.g, 9), round(rd.run.k_n, 9)) for rd in used).most_common(1)
        rh = [rd for rd in used if combo and (round(rd.run.g, 9), round(rd.run.k_n, 9)) == combo[0][0]]
    across = {"qs_max_hz": qs_max}
    across["mu_kappa"] = fit_mu_kappa(qs)
    # pooled quasi-static laws
    across["mu_pstar"] = fits.fit_mu_pstar(pooled(qs, "p_star"), pooled(qs, "mu"), pooled_err(qs, "mu"))
    across["packing"] = fits.fit_packing(pooled(qs, "nu"), pooled(qs, "p_star"), pooled_err(qs, "p_star"),
                                         pooled_err(qs, "nu"))
    across["fdev_pstar"] = fits.fit_fdev_pstar(pooled(qs, "p_star"), pooled(qs, "F_dev"), pooled_err(qs, "F_dev"))
    across["mu_fdev"] = fits.fit_mu_fdev(pooled(qs, "F_dev"), pooled(qs, "mu"), pooled_err(qs, "mu"),
                                         pooled_err(qs, "F_dev"))
    fit_rheology(rh, args, across)
    return qs, rh, across


def fit_mu_kappa(qs):
    """mu_0global(kappa) over the quasi-static units' per-run fits (at least 4 distinct kappa)."""
    pts = [(rd.run.kappa, rd.fits["origin_line"].value("mu_0global"), rd.fits["origin_line"].error("mu_0global"))
           for rd in qs if rd.fits["origin_line"].ok]
    distinct = len({round(math.log10(t[0]), 6) for t in pts if t[0] > 0})
    if distinct < 4:
        f = fits.fit_mu_kappa([], [])
        f.n = len(pts)
        f.message = f"too few distinct kappa ({distinct} < 4) among the quasi-static runs"
    else:
        f = fits.fit_mu_kappa([t[0] for t in pts], [t[1] for t in pts], [t[2] for t in pts])
    f.extra["runs"] = [rd.name for rd in qs if rd.fits["origin_line"].ok]
    return f


def fit_rheology(rh, args, across):
    """mu(I), the log law below I* and F_dev(I) at fixed pressure over the rheology set."""
    I, mu, smu = pooled(rh, "I"), pooled(rh, "mu"), pooled_err(rh, "mu")
    across["mu_I"] = fits.fit_mu_I(I, mu, smu)
    mu0 = across["mu_I"].value("mu_0") if across["mu_I"].ok else None
    across["mu_log"] = fits.fit_mu_log(I, mu, mu0, smu, I_max=args.I_star_max)
    ps = pooled(rh, "p_star")
    fd, sfd = pooled(rh, "F_dev"), pooled_err(rh, "F_dev")
    good = np.isfinite(ps) & (ps > 0)
    if good.any():
        med = float(np.median(ps[good]))
        lo, hi = med / args.fdev_p_window, med * args.fdev_p_window
        win = good & (ps >= lo) & (ps <= hi)
        across["fdev_I"] = fits.fit_fdev_I(I[win], fd[win], sfd[win] if sfd is not None else None)
        across["fdev_I_window"] = f"[{lo:.3g}, {hi:.3g}]"
    else:
        across["fdev_I"] = fits.fit_fdev_I([], [])


# ---------------------------------------------------------------------------- replicas

def scene_as_run(run):
    """The scene as run (run.json scene_as_run, every key with its value), parsed; {} if absent."""
    try:
        return tomllib.loads(run.run_json.get("scene_as_run") or "")
    except (ValueError, TypeError):
        return {}


def replica_key(run):
    """What replicas of one point share: g, k_n, Omega/2pi and the scene as run without what may
    differ between replicas (scene.seed, the packing file, output and parallel keys)."""
    sc = scene_as_run(run)
    sc.get("scene", {}).pop("seed", None)
    sc.get("preparation", {}).pop("packing", None)
    for section in ("output", "parallel"):
        sc.pop(section, None)
    return (round(run.g, 9), round(run.k_n, 9), round(run.rotation_hz, 12), json.dumps(sc, sort_keys=True))


def replica_groups(runs):
    """The usable runs that are replicas of one point (replica_key), groups of two or more."""
    groups = {}
    for r in runs:
        if r.ok:
            groups.setdefault(replica_key(r), []).append(r)
    return [g for _, g in sorted(groups.items(), key=lambda kv: kv[0][:3]) if len(g) > 1]


def packing_of(run):
    """The packing a run sheared, as its run.json says: a file (resolved from the run directory)
    for a prepared or imported packing, else its own fill with its scene.seed; None if unsaid."""
    src = (run.run_json.get("protocol") or {}).get("packing_source")
    if not isinstance(src, str):
        return None
    if src.startswith("filled"):
        seed = scene_as_run(run).get("scene", {}).get("seed")
        return None if seed is None else f"its own fill with scene.seed = {seed}"
    path = src.split(" (")[0]
    return f"the packing {(run.dir / path).resolve()}"


def data_of(run):
    """The data of a run's fields.h5 (its CRC-32: the stored one, else computed)."""
    try:
        crc = run.attrs.get("checksum_crc32")
        return f"identical fields.h5 data (CRC-32 {int(crc if crc is not None else fields_checksum(run.path)):#010x})"
    except (OSError, ValueError, TypeError):
        return None


def refuse_duplicates(members):
    """Replicas must be independent: runs that sheared the same packing (same seed and fill, or
    the same packing file), or whose fields are the same data, are copies of one run."""
    same = {}
    for r in members:
        for what in (packing_of(r), data_of(r)):
            if what:
                same.setdefault(what, []).append(r)
    dups = {}
    for what, rs in same.items():
        if len(rs) > 1:
            dups.setdefault(tuple(str(r.dir) for r in rs), what)
    if dups:
        raise InputError("runs of one point that are copies of one run, not independent replicas (a spread of "
                         "copies says nothing about the packing-to-packing spread):\n"
                         + "\n".join(f"  {', '.join(d)}: {what}" for d, what in dups.items())
                         + "\ngive each replica its own scene.seed (tools/sweep: replicas = N), or leave the copies out")


def ensemble_name(members, taken):
    """point.json's replica_group of the members (tools/sweep), else their names' common stem."""
    groups = {(m.point or {}).get("replica_group") for m in members}
    name = groups.pop() if len(groups) == 1 and None not in groups else ""
    if not name:
        stem = re.sub(r"[_-]*(seed|rep|replica|r)?[_-]*$", "", _common_prefix([m.name for m in members]))
        r = members[0]
        name = stem or f"g{r.g:g}_kn{r.k_n:g}_f{r.rotation_hz:g}"
    return name if name not in taken else f"{name}_ensemble"


def _common_prefix(names):
    p = names[0]
    for n in names[1:]:
        while not n.startswith(p):
            p = p[:-1]
    return p


def ensembles(pairs):
    """Per replica group: the spread of the replicas' own mu_0global against its time error
    (a time average cannot see the packing-to-packing, quenched, disorder; the replicas'
    spread can), and the ensemble's fit of tau = mu_0global p over its combined bins."""
    out = []
    for ens, members in pairs:
        ok = [rd for rd in members if rd.n and rd.fits["origin_line"].ok]
        if len(ok) < 2:
            continue
        v = np.array([rd.fits["origin_line"].value("mu_0global") for rd in ok])
        e = np.array([rd.fits["origin_line"].error("mu_0global") for rd in ok])
        f = ens.fits.get("origin_line")
        out.append({"name": ens.name, "g": ens.run.g, "k_n": ens.run.k_n, "rotation_hz": ens.run.rotation_hz,
                    "runs": [rd.name for rd in ok], "replicas": len(members),
                    "mu_0global_mean": float(v.mean()), "mu_0global_seed_std": float(v.std(ddof=1)),
                    "mu_0global_ensemble_error": float(v.std(ddof=1) / math.sqrt(len(v))),
                    "mu_0global_time_error": float(np.sqrt((e ** 2).mean()) / math.sqrt(len(v))),
                    "mu_0global_ensemble_fit": f.value("mu_0global") if f is not None and f.ok else None,
                    "mu_0global_ensemble_fit_error": f.error("mu_0global") if f is not None and f.ok else None})
    return out


def _finite(o):
    if isinstance(o, float):
        return o if math.isfinite(o) else None
    if isinstance(o, dict):
        return {k: _finite(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [_finite(v) for v in o]
    if isinstance(o, np.generic):
        return _finite(o.item())
    return o


def main(argv=None):
    ap = argparse.ArgumentParser(prog="tools/rheology.py", description=__doc__.split("\n\n")[1],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("sweep_out_dir", help="a sweep's output root (or a folder of runs, or one run directory)")
    ap.add_argument("--out", help="report directory (default SWEEP_OUT_DIR/report_MODE)")
    ap.add_argument("--mode", choices=("quasistatic", "rheology"), default="quasistatic",
                    help="shear-band threshold: 10 Omega/2pi (quasistatic) or Omega/2pi (rheology)")
    ap.add_argument("--qs-max-hz", type=float, help="quasi-static set: runs with Omega/2pi at most this "
                                                    "(default: the most common rate)")
    ap.add_argument("--all-runs", action="store_true", help="rheology fits over every run, not only the most "
                                                            "common (g, k_n)")
    ap.add_argument("--I-star-max", type=float, help="log law: start from the bins with I below this")
    ap.add_argument("--fdev-p-window", type=float, default=2.0,
                    help="F_dev(I) at fixed pressure: bins within this factor of the median p* (default 2)")
    ap.add_argument("--error-bars", choices=("ensemble", "time"), default="ensemble",
                    help="the plots' error bars of a point run as replicas: the ensemble error over its replicas "
                         "(default: it covers the packing-to-packing spread) or the time error of their mean")
    ap.add_argument("--nu-min", type=float, default=0.0,
                    help="also leave out shear-band bins with nu below this (dilute, collisional bins of fast "
                         "runs; default 0: fields.h5's valid flag already leaves out wall and surface bins)")
    args = ap.parse_args(argv)
    root = Path(args.sweep_out_dir)
    if not root.is_dir():
        print(f"tools/rheology.py: error: {root}: no such directory", file=sys.stderr)
        return 2
    out = Path(args.out) if args.out else root / f"report_{args.mode}"
    try:
        rds, across, made = analyse(root, out, args.mode, args)
    except InputError as e:
        print(f"tools/rheology.py: error: {e}", file=sys.stderr)
        return 2
    single = [rd for rd in rds if rd.replicas == 1]
    n_ens = len(rds) - len(single)
    n_ok = sum(1 for rd in single if rd.n)
    n_fit = sum(1 for k, f in across.items() if isinstance(f, fits.FitResult) and f.ok)
    n_all = sum(1 for f in across.values() if isinstance(f, fits.FitResult))
    print(f"tools/rheology.py: {len(single)} run(s), {n_ok} with shear-band bins"
          + (f", {n_ens} replica ensemble(s)" if n_ens else "") + f"; {n_fit}/{n_all} across-run fits done; "
          f"report {out / 'report.md'}, {len(made)} plots")
    return 0 if n_ok else 1


if __name__ == "__main__":
    sys.exit(main())
