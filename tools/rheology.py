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
Exit status: 0 when at least one run was analysed, 1 when none had usable fields, 2 on bad
arguments or inputs that cannot be analysed (a fields.h5 that fails its checksum).
"""
from __future__ import annotations

import argparse
import csv
import json
import math
import sys
from collections import Counter
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import matplotlib  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.colors import LogNorm, Normalize  # noqa: E402

from sbdem_tools import fits  # noqa: E402
from sbdem_tools.fields import Run, find_runs  # noqa: E402

CSV_COLUMNS = ["run", "r_m", "z_m", "p_Pa", "p_stderr", "tau_Pa", "tau_stderr", "mu", "mu_stderr", "nu",
               "nu_stderr", "gammadot_1_s", "I", "I_k", "p_star", "p_star_stderr", "F_dev", "F_dev_stderr",
               "angular_velocity_rad_s", "kappa", "g_m_s2", "k_n_N_m", "rotation_hz", "gammadot_c_1_s",
               "quasistatic_set", "rheology_set"]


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


def _placeholder(path, made, why):
    fig, ax = plt.subplots(figsize=(6, 4.5))
    _no_data(ax, f"plot failed: {why}"[:120])
    _save(fig, path, made)


def plot_all(out, rds, qs, rh, across, mode, made, notes):
    """Every plot of SPEC 6; a plot that fails is replaced by a placeholder and noted."""
    used = [rd for rd in rds if rd.n]
    qs_used = [rd for rd in qs if rd.n]
    rh_used = [rd for rd in rh if rd.n]

    def tau_vs_p(fig, ax):
        if not used:
            return _no_data(ax)
        p, tau, gd = pooled(used, "p"), pooled(used, "tau"), pooled(used, "gammadot")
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

    def mu_vs_kappa(fig, ax):
        pts = [(rd.run.kappa, rd.fits["origin_line"].value("mu_0global"), rd.fits["origin_line"].error("mu_0global"),
                rd in qs) for rd in used if rd.fits["origin_line"].ok and np.isfinite(rd.run.kappa)]
        ax.set_xlabel("kappa = m g / (k_n d)")
        ax.set_ylabel("mu_0global")
        if not pts:
            return _no_data(ax, "no per-run fit")
        for inset, style in ((True, dict(fmt="o", color="C0", label="quasi-static runs")),
                             (False, dict(fmt="o", mfc="none", color="C3", label="other runs (not fitted)"))):
            sub = [t for t in pts if t[3] == inset]
            if sub:
                ax.errorbar([t[0] for t in sub], [t[1] for t in sub], yerr=[t[2] for t in sub], capsize=3, **style)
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
            _colour_scatter(fig, ax, x[m], y[m], kap[m], "kappa", "plasma")
            if fit is not None and fit.ok:
                lo, hi = x[m].min(), x[m].max()
                xx = np.geomspace(lo, hi, 200) if logx else np.linspace(lo, hi, 200)
                yy = transform(xx, fit) if transform else fit.model(xx)
                ax.plot(xx, yy, "k-", lw=1.2, label=fit.formula)
                ax.legend(fontsize=8)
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
        L.append("## Seeds of one point")
        L.append("")
        L.append("Points run with several seeds (other packings): the mean of their mu_0global with the "
                 "ensemble error (the seeds' spread / sqrt(n)) beside the time error (the runs' own errors "
                 "combined). An ensemble error well above the time error is quenched disorder that no "
                 "single run's time average can show.")
        L.append("")
        L.append("| g [m/s²] | k_n [N/m] | Ω/2π [1/s] | seeds | μ_0global | ensemble error | time error |")
        L.append("|---|---|---|---|---|---|---|")
        for e in ens:
            L.append(f"| {g4(e['g'])} | {g4(e['k_n'])} | {g4(e['rotation_hz'])} | {len(e['runs'])} | "
                     f"{g4(e['mu_0global_mean'])} | {g4(e['mu_0global_ensemble_error'])} | "
                     f"{g4(e['mu_0global_time_error'])} |")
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
                     "rheology_set": int(rd in rh)}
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
    dirs = find_runs(root)
    runs = [Run(d) for d in dirs]
    corrupt = [r.error for r in runs if r.corrupt]
    if corrupt:
        raise InputError("\n".join(corrupt))
    rds = [RunData(r, mode, args.nu_min) for r in runs]
    for rd in rds:
        if rd.n:
            rd.fit()
        elif rd.note:
            notes.append(f"{rd.name}: {rd.note}")
    used = [rd for rd in rds if rd.n]
    # the sets
    qs_max = args.qs_max_hz if args.qs_max_hz is not None else most_common([rd.run.rotation_hz for rd in used])
    qs = [rd for rd in used if qs_max is not None and rd.run.rotation_hz <= qs_max * (1 + 1e-9)]
    if args.all_runs:
        rh = list(used)
    else:
        combo = Counter((round(rd.run.g, 9), round(rd.run.k_n, 9)) for rd in used).most_common(1)
        rh = [rd for rd in used if combo and (round(rd.run.g, 9), round(rd.run.k_n, 9)) == combo[0][0]]
    across = {"qs_max_hz": qs_max}
    # across runs: mu_0global(kappa)
    pts = [(rd.run.kappa, rd.fits["origin_line"].value("mu_0global"), rd.fits["origin_line"].error("mu_0global"))
           for rd in qs if rd.fits["origin_line"].ok]
    distinct = len({round(math.log10(t[0]), 6) for t in pts if t[0] > 0})
    if distinct < 4:
        f = fits.fit_mu_kappa([], [])
        f.n = len(pts)
        f.message = f"too few distinct kappa ({distinct} < 4) among the quasi-static runs"
        across["mu_kappa"] = f
    else:
        across["mu_kappa"] = fits.fit_mu_kappa([t[0] for t in pts], [t[1] for t in pts], [t[2] for t in pts])
    across["mu_kappa"].extra["runs"] = [rd.name for rd in qs if rd.fits["origin_line"].ok]
    # pooled quasi-static laws
    across["mu_pstar"] = fits.fit_mu_pstar(pooled(qs, "p_star"), pooled(qs, "mu"), pooled_err(qs, "mu"))
    across["packing"] = fits.fit_packing(pooled(qs, "nu"), pooled(qs, "p_star"), pooled_err(qs, "p_star"),
                                         pooled_err(qs, "nu"))
    across["fdev_pstar"] = fits.fit_fdev_pstar(pooled(qs, "p_star"), pooled(qs, "F_dev"), pooled_err(qs, "F_dev"))
    across["mu_fdev"] = fits.fit_mu_fdev(pooled(qs, "F_dev"), pooled(qs, "mu"), pooled_err(qs, "mu"),
                                         pooled_err(qs, "F_dev"))
    # rheology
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
    if not used:
        notes.append("no run had selected bins: every fit is reported as not done")
    # outputs
    out.mkdir(parents=True, exist_ok=True)
    (out / "maps").mkdir(exist_ok=True)
    made = []
    plot_all(out, rds, qs, rh, across, mode, made, notes)
    for rd in rds:
        if rd.run.ok and rd.run.get("gammadot") is not None:
            try:
                plot_map(out / "maps" / f"{rd.name}.png", rd, made)
            except Exception as e:  # a broken map must not lose the report
                notes.append(f"{rd.name}: map not drawn: {e}")
                plt.close("all")
    write_csv(out / "bins.csv", rds, qs, rh)
    across["ensembles"] = ensembles(rds)
    fj = {"root": str(root), "mode": mode, "qs_max_hz": qs_max, "nu_min": args.nu_min,
          "runs": {rd.name: {"g": rd.run.g, "k_n": rd.run.k_n, "rotation_hz": rd.run.rotation_hz,
                             "kappa": rd.run.kappa, "gammadot_c": rd.gc, "bins": rd.n, "bins_low_nu": rd.n_low_nu,
                             "note": rd.note,
                             "quasistatic_set": rd in qs, "rheology_set": rd in rh,
                             "fits": {k: f.as_dict() for k, f in rd.fits.items()}} for rd in rds},
          "across": {k: (v.as_dict() if isinstance(v, fits.FitResult) else v) for k, v in across.items()}}
    (out / "fits.json").write_text(json.dumps(_finite(fj), indent=1) + "\n")
    write_report(out, root, mode, rds, qs, rh, across, notes, made, args)
    return rds, across, made


def ensembles(rds):
    """Runs of one physical point (g, k_n, Omega/2pi) with several seeds: the spread of their
    per-run mu_0global against its time error. A time average cannot see the packing-to-packing
    (quenched) disorder; the seeds' spread can: the ensemble error beside the time error."""
    groups = {}
    for rd in rds:
        if not rd.n or not rd.fits["origin_line"].ok:
            continue
        key = (round(rd.run.g, 9), round(rd.run.k_n, 9), round(rd.run.rotation_hz, 12))
        groups.setdefault(key, []).append(rd)
    out = []
    for (g, kn, hz), members in sorted(groups.items()):
        if len(members) < 2:
            continue
        v = np.array([rd.fits["origin_line"].value("mu_0global") for rd in members])
        e = np.array([rd.fits["origin_line"].error("mu_0global") for rd in members])
        out.append({"g": g, "k_n": kn, "rotation_hz": hz, "runs": [rd.name for rd in members],
                    "mu_0global_mean": float(v.mean()), "mu_0global_seed_std": float(v.std(ddof=1)),
                    "mu_0global_ensemble_error": float(v.std(ddof=1) / math.sqrt(len(v))),
                    "mu_0global_time_error": float(np.sqrt((e ** 2).mean()) / math.sqrt(len(v)))})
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
    n_ok = sum(1 for rd in rds if rd.n)
    n_fit = sum(1 for k, f in across.items() if isinstance(f, fits.FitResult) and f.ok)
    n_all = sum(1 for f in across.values() if isinstance(f, fits.FitResult))
    print(f"tools/rheology.py: {len(rds)} run(s), {n_ok} with shear-band bins; {n_fit}/{n_all} across-run fits done; "
          f"report {out / 'report.md'}, {len(made)} plots")
    return 0 if n_ok else 1


if __name__ == "__main__":
    sys.exit(main())
