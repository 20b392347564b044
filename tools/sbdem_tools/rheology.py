"""tools/rheology.py SWEEP_OUT_DIR [--out REPORT_DIR] [--mode quasistatic|rheology]
tools/rheology.py --from-bins BINS.csv --out REPORT_DIR [--mode ...]

The analysis of SPEC section 6 over a sweep's runs (the point directories of tools/sweep, or
any folder of run directories, or one run directory): reads each run's fields.h5 and run.json,
selects the shear-band bins (valid, gammadot > gammadot_c with gammadot_c = 10 Omega/2pi in
the quasi-static analysis, Omega/2pi in the rheology one; fields.h5 marks a bin valid only where
every field means what its name says: at least 90 % of it bulk material, a mean diameter or more
beyond the glued shells and below the free surface; a valid bin with no valid bin beside it in
its row is a sliver between walls, not bulk, and is left out here and blank in the maps;
--nu-min, default 0, can leave out dilute bins on top of that), fits the laws with 1-sigma
parameter errors (tools/sbdem_tools/fits.py: bounded least squares with the physical bounds,
the errors of x and y both used where both exist, errors scaled up by sqrt(chi2_red) when the
scatter exceeds the stated errors, each parameter judged constrained by the data or not; a law
with a parameter not constrained is reported as such and its curve is not drawn), and writes to
REPORT_DIR (default SWEEP_OUT_DIR/report_MODE):

  report.md       fitted parameters per run and across runs (value +- error, constrained or
                  why not, chi2_red, what the error bars contain); fits not done, with the reason
  fits.json       the same, machine readable; "laws" and "parameters" name each law's
                  parameters as kappa_law.mu_r, local_mu.beta1, packing.nu_c, ... (LAWS below)
  bins.csv        every selected bin (run, r, z, p, tau, mu, nu, gammadot, I, p_star, F_dev,
                  the shape factors, ...), enough to make the report again (--from-bins)
  *.png, *.pdf    tau vs p coloured by gammadot; mu_0global vs kappa (log-linear); mu, nu,
                  F_dev and the stress and fabric shape factors vs p* (log x); mu vs F_dev;
                  mu and F_dev vs I: every point with its error bars (x and y), colour by g
                  (by Omega/2pi against I), marker by k_n, one legend; maps/RUN.png: angular
                  velocity, gammadot, p and mu over (r, z) with the band's edge

Which runs feed which fit:
  per run       tau = mu_0global p (through the origin); p* = a* (nu - nu_c); mu = mu_iso + b F_dev
  quasi-static  runs whose rotation rate is at most --qs-max-hz (default: the most common rate
                of the sweep, the lowest of those tied, i.e. the quasi-static rows), not dilute:
                mu_0global(kappa), mu(p*), p*(nu), F_dev(p*), mu(F_dev) over their pooled bins
  rheology      runs with the most common (g, k_n) (the rotation-rate rows and the quasi-static
                row at that g, k_n; --all-runs: every run), not dilute: mu(I), the log law below
                I*, F_dev(I) at fixed pressure (bins within a factor --fdev-p-window of the
                median p* of that set)
  dilute        a run whose shear-band bins have a median nu below --dense-nu (default 0.55,
                about random loose packing: below it no lasting contact network carries the
                stress) is dilute: its per-run fits are reported, its points drawn open, and it
                is left out of every law above (--keep-dilute keeps it in the rheology fits)
Replicas (runs of one point with other seeds: tools/sweep's replicas = N, or any runs whose
scene as run differs only in scene.seed, the packing file, output and parallel keys): combined
per bin into one ensemble (tools/sbdem_tools/fields.py Ensemble: the replicas' mean, the ensemble
error max(spread/sqrt(N), time error of the mean) below 10 replicas, the spread's alone from
10 on), which the fits and plots use in place of its replicas; the plots' error bars are the
ensemble errors (--error-bars time: the time errors), labelled. Runs of one point that sheared
the same packing (same scene.seed and fill, or one packing file) or hold the same data are
copies, not replicas: refused (exit 2) naming their directories.
--from-bins BINS.csv: the report again from a bins.csv this tool wrote (the runs' fields.h5 not
at hand): its bins stand for the valid bins of each run (a bin with no other bin beside it in
its row is left out, as above), selected again at the mode's gammadot_c (which must not be below
the file's); no maps. Make it from the widest selection (a --mode rheology bins.csv).
Exit status: 0 when at least one run was analysed, 1 when none had usable fields, 2 on bad
arguments or inputs that cannot be analysed (a fields.h5 that fails its checksum, copies of one
run offered as replicas, a bins.csv that lacks columns or bins).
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

import matplotlib  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.colors import LogNorm  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402
from matplotlib.ticker import LogLocator, NullFormatter, FuncFormatter  # noqa: E402

from . import fits  # noqa: E402
from .fields import FEW_REPLICAS, Ensemble, Run, fields_checksum, find_runs  # noqa: E402

CSV_COLUMNS = ["run", "r_m", "z_m", "p_Pa", "p_stderr", "tau_Pa", "tau_stderr", "mu", "mu_stderr", "nu",
               "nu_stderr", "gammadot_1_s", "I", "I_k", "p_star", "p_star_stderr", "F_dev", "F_dev_stderr",
               "angular_velocity_rad_s", "kappa", "g_m_s2", "k_n_N_m", "rotation_hz", "gammadot_c_1_s",
               "quasistatic_set", "rheology_set", "replicas",
               # added by issue 27 (after the older columns, which keep their places)
               "I_stderr", "stress_shape", "stress_shape_stderr", "fabric_shape", "fabric_shape_stderr", "dilute"]

# bins.csv column -> (the field, its error column)
CSV_FIELDS = {"r": ("r_m", None), "z": ("z_m", None), "p": ("p_Pa", "p_stderr"), "tau": ("tau_Pa", "tau_stderr"),
              "mu": ("mu", "mu_stderr"), "nu": ("nu", "nu_stderr"), "gammadot": ("gammadot_1_s", None),
              "I": ("I", "I_stderr"), "I_k": ("I_k", None), "p_star": ("p_star", "p_star_stderr"),
              "F_dev": ("F_dev", "F_dev_stderr"), "angular_velocity": ("angular_velocity_rad_s", None),
              "stress_shape": ("stress_shape", "stress_shape_stderr"),
              "fabric_shape": ("fabric_shape", "fabric_shape_stderr")}
FIELDS = ("p", "tau", "mu", "nu", "gammadot", "I", "I_k", "p_star", "F_dev", "angular_velocity", "stress_shape",
          "fabric_shape")

DENSE_NU = 0.55  # --dense-nu: below this median nu a run's band is dilute (random loose packing ~0.55)

# fits.json "laws": the study's name of each law (issue 27 item 5) -> (the fit's key, {name: fit's name})
LAWS = {
    "kappa_law": ("mu_kappa", {"mu_r": "mu_r", "kappa_0": "kappa_0", "alpha": "alpha"}),
    "local_mu": ("mu_pstar", {"mu_r": "mu_r", "p_star_sigma": "p*_sigma", "beta1": "beta1"}),
    "packing": ("packing", {"nu_c": "nu_c", "a_star": "a*"}),
    "fabric": ("fdev_pstar", {"F_r": "F_r", "p_star_F": "p*_F", "beta2": "beta2"}),
    "fabric_correlation": ("mu_fdev", {"b": "b", "mu_iso": "mu_iso"}),
    "rate": ("mu_I", {"mu_0": "mu_0", "mu_2": "mu_2", "I_0": "I_0"}),
    "rate_log": ("mu_log", {"alpha": "alpha", "I_star": "I*"}),
    "rate_fabric": ("fdev_I", {"F_0": "F_0", "F_2": "F_2", "I_0": "I_0F"}),
}


# ---------------------------------------------------------------------------- formatting

def pm(v, e):
    """value +- error with the error to 2 significant digits (an error far above the value:
    both to 2 significant digits)."""
    if v is None or not math.isfinite(v):
        return "-"
    if e is None or not math.isfinite(e) or e <= 0:
        return f"{v:.4g}" if e is None or not (isinstance(e, float) and math.isinf(e)) else f"{v:.4g} ± inf"
    if e > 10 * abs(v):
        return f"{v:.2g} ± {e:.2g}"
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

def isolated_in_row(r, z, dr):
    """Per bin (centres r, z): no other bin of the set in its row (same z) within one bin
    spacing dr in r. The material of a toroidal bin's row is never one bin wide; such a bin is
    a sliver between glued shells (at the split of the bottom, say), not bulk."""
    r, z = np.asarray(r, dtype=float), np.asarray(z, dtype=float)
    out = np.ones(r.shape, bool)
    tol = 1e-6 * max(float(np.max(np.abs(z))) if z.size else 1.0, 1e-12)
    for i in range(r.size):
        row = (np.abs(z - z[i]) <= tol) & (np.abs(r - r[i]) <= 1.01 * dr) & (np.arange(r.size) != i)
        out[i] = not row.any()
    return out


class BinsRun:
    """A run as bins.csv gives it (--from-bins): its numbers, no fields."""

    def __init__(self, name, row, path):
        self.name, self.dir, self.path = name, Path(path).parent, Path(path)
        num = lambda k: float(row[k]) if row.get(k) not in (None, "") else math.nan  # noqa: E731
        self.g, self.k_n, self.rotation_hz, self.kappa = num("g_m_s2"), num("k_n_N_m"), num("rotation_hz"), num("kappa")
        self.omega = 2 * math.pi * self.rotation_hz
        self.gammadot_c_file = num("gammadot_c_1_s")
        self.replicas = int(float(row.get("replicas") or 1))
        self.members, self.error, self.corrupt, self.ok = [], None, False, True
        self.run_json, self.point = {}, {}

    def get(self, name):
        return None

    def gammadot_c(self, mode):
        return (10.0 if mode == "quasistatic" else 1.0) * self.rotation_hz


class RunData:
    """A run's selected bins (1-D arrays) and its per-run fits."""

    def __init__(self, run, mode, nu_min=0.0, dense_nu=DENSE_NU, rows=None):
        self.run = run
        self.name = run.name
        self.gc = run.gammadot_c(mode)
        self.bins = {}
        self.fits = {}
        self.n = 0
        self.n_low_nu = 0   # shear-band bins left out for nu < nu_min
        self.n_isolated = 0  # valid bins left out: no valid bin beside them in their row
        self.replicas = getattr(run, "replicas", 1)  # > 1: an Ensemble of that many replicas
        self.replica_of = None  # the ensemble's name, for a replica combined into one
        self.note = ""
        self.mask = None
        self.dilute = False
        self.nu_median = math.nan
        if rows is not None:
            self._from_rows(rows, nu_min)
        elif not run.ok:
            self.note = run.error
            return
        else:
            self._from_fields(run, nu_min)
        if self.n:
            nu = self.bins["nu"]
            if np.isfinite(nu).any():
                self.nu_median = float(np.nanmedian(nu))
                self.dilute = self.nu_median < dense_nu

    def _select(self, valid, gd, p, nu, nu_min):
        sel = valid & np.isfinite(gd) & (gd > self.gc) & np.isfinite(p) & (p > 0)
        if nu is not None and nu_min > 0:
            # a bin that is mostly empty (free surface) or mostly glued wall particles (the bottom
            # row) is no dense flow: its mu, nu and F_dev would dominate every fit
            low = sel & ~(np.isfinite(nu) & (nu >= nu_min))
            self.n_low_nu = int(low.sum())
            sel = sel & ~low
        return sel

    def _from_fields(self, run, nu_min):
        need = [n for n in ("p", "tau", "gammadot") if run.get(n) is None]
        if need:
            self.note = f"fields.h5 lacks {', '.join(need)}"
            return
        if not math.isfinite(self.gc):
            self.note = "no rotation rate in run.json (parameters.omega_rad_s)"
            return
        R, Z = np.meshgrid(run.r, run.z, indexing="ij")
        valid = np.asarray(run.valid, bool).copy()
        dr = float(np.min(np.diff(run.r))) if len(run.r) > 1 else np.inf
        iso = np.zeros_like(valid)
        iso[valid] = isolated_in_row(R[valid], Z[valid], dr)
        self.n_isolated = int(iso.sum())
        self.bulk = valid & ~iso
        sel = self._select(self.bulk, run.get("gammadot"), run.get("p"), run.get("nu"), nu_min)
        self.mask = sel
        self.bins["r"], self.bins["z"] = R[sel], Z[sel]
        for name in FIELDS:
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

    def _from_rows(self, rows, nu_min):
        def col(key):
            if key is None or key not in rows[0]:
                return None
            return np.array([float(r[key]) if r[key] not in ("", None) else np.nan for r in rows])

        r, z = col("r_m"), col("z_m")
        ur = np.unique(r)
        dr = float(np.min(np.diff(ur))) if len(ur) > 1 else np.inf
        iso = isolated_in_row(r, z, dr)
        self.n_isolated = int(iso.sum())
        gd, p, nu = col("gammadot_1_s"), col("p_Pa"), col("nu")
        sel = self._select(~iso, gd, p, nu, nu_min)
        for name, (key, ekey) in CSV_FIELDS.items():
            a = col(key)
            self.bins[name] = a[sel] if a is not None else np.full(int(sel.sum()), np.nan)
            if name in ("r", "z"):
                continue
            e = col(ekey)
            self.bins[name + "_stderr"] = e[sel] if e is not None else None
            self.bins[name + "_time_stderr"] = e[sel] if e is not None and self.replicas == 1 else None
        self.n = int(sel.sum())
        if self.n == 0:
            self.note = f"no bin of the file with gammadot > {self.gc:.3g} 1/s"

    def col(self, name):
        return self.bins.get(name)

    def err(self, name):
        return self.bins.get(name + "_stderr")

    def bars(self):
        """What this unit's error bars are."""
        if self.replicas > 1:
            return f"ensemble error over {self.replicas} replicas"
        return "time error of one run"

    def fit(self):
        b = self
        why = f"{self.bars()} (fields' NAME_stderr)"
        self.fits["origin_line"] = fits.fit_origin_line(b.col("p"), b.col("tau"), b.err("tau"),
                                                        sigma_x=b.err("p"), error_bars=why)
        self.fits["packing"] = fits.fit_packing(b.col("nu"), b.col("p_star"), b.err("p_star"), b.err("nu"),
                                                error_bars=why)
        self.fits["mu_fdev"] = fits.fit_mu_fdev(b.col("F_dev"), b.col("mu"), b.err("mu"), b.err("F_dev"),
                                                error_bars=why)


def pooled(rds, name):
    parts = [rd.col(name) for rd in rds if rd.n]
    return np.concatenate(parts) if parts else np.array([])


def pooled_err(rds, name):
    if not rds or any(rd.n and rd.err(name) is None for rd in rds):
        return None
    parts = [rd.err(name) for rd in rds if rd.n]
    return np.concatenate(parts) if parts else None


def bars_of(units):
    """What the pooled points' error bars contain, in words."""
    used = [u for u in units if u.n]
    single = sum(1 for u in used if u.replicas == 1)
    ens = [u for u in used if u.replicas > 1]
    parts = []
    if single:
        parts.append(f"time errors (blocking, fields' NAME_stderr) of {single} single run{'s' if single > 1 else ''}: "
                     f"no packing-to-packing spread in them")
    if ens:
        ns = sorted({u.replicas for u in ens})
        parts.append(f"ensemble errors of {len(ens)} point{'s' if len(ens) > 1 else ''} over "
                     f"{'/'.join(map(str, ns))} replicas")
    return "; ".join(parts) or "none"


def most_common(values):
    """The most common value; of values tied, the lowest (the quasi-static rate among rows that
    each have their own)."""
    vals = [v for v in values if v is not None and math.isfinite(v)]
    if not vals:
        return None
    counts = Counter(round(v, 12) for v in vals)
    top = max(counts.values())
    return min(v for v, c in counts.items() if c == top)


# ---------------------------------------------------------------------------- plots

MARKERS = ["o", "s", "^", "D", "v", "P", "X", "*", "h", "<", ">"]
SUPERSCRIPT = str.maketrans("-0123456789", "⁻⁰¹²³⁴⁵⁶⁷⁸⁹")


def _save(fig, path, made):
    """PNG and PDF beside it (the PDF without a creation date, so a report made again from the
    same files is the same)."""
    fig.savefig(path, dpi=120, bbox_inches="tight")
    fig.savefig(Path(path).with_suffix(".pdf"), bbox_inches="tight", metadata={"CreationDate": None})
    plt.close(fig)
    made.append(path)


def _no_data(ax, text="no selected bins"):
    ax.text(0.5, 0.5, text, ha="center", va="center", transform=ax.transAxes, wrap=True)


def _title(ax, text, width=80):
    """A title wrapped to lines of at most width characters (its own line breaks kept)."""
    import textwrap
    ax.set_title("\n".join(textwrap.fill(t, width) for t in text.split("\n")), fontsize=9)


def _sci(v, _pos=None):
    """A tick label of a log axis: 2×10⁻³, 10⁻³, or plain for 0.1 ... 1000."""
    if v <= 0 or not math.isfinite(v):
        return ""
    e = int(math.floor(math.log10(v) + 1e-9))
    m = v / 10 ** e
    if -1 <= e <= 2:
        return f"{v:g}"
    mant = f"{m:.0f}" if abs(m - round(m)) < 1e-6 else f"{m:.1f}"
    return (f"{mant}×" if mant != "1" else "") + "10" + str(e).translate(SUPERSCRIPT)


def _log_axis(ax, which, values):
    """A log axis whose labels never overlap: ticks at 1, 2, 3, 5 times the powers of ten over
    a span below a decade, 1, 2, 5 times below two, the decades alone over more; minor ticks unlabelled; a span
    below 0.6 decades is widened around the data so that two labelled ticks show."""
    (ax.set_xscale if which == "x" else ax.set_yscale)("log")
    axis = ax.xaxis if which == "x" else ax.yaxis
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v) & (v > 0)]
    if not v.size:
        return
    lo, hi = float(v.min()), float(v.max())
    dec = math.log10(hi / lo)
    if dec < 0.6:
        pad = 10 ** ((0.6 - dec) / 2 + 0.05)
        (ax.set_xlim if which == "x" else ax.set_ylim)(lo / pad, hi * pad)
    if dec < 1.0:
        axis.set_major_locator(LogLocator(base=10, subs=(1.0, 2.0, 3.0, 5.0), numticks=30))
    elif dec < 2.0:
        axis.set_major_locator(LogLocator(base=10, subs=(1.0, 2.0, 5.0), numticks=30))
    else:
        axis.set_major_locator(LogLocator(base=10, numticks=12 if dec < 8 else 6))
    axis.set_major_formatter(FuncFormatter(_sci))
    axis.set_minor_formatter(NullFormatter())


def _log_colorbar(cb, values):
    """Ticks of a log colour bar as _log_axis sets those of an axis."""
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v) & (v > 0)]
    dec = math.log10(v.max() / v.min()) if v.size else 0.0
    subs = (1.0, 2.0, 3.0, 5.0) if dec < 1.0 else (1.0, 2.0, 5.0) if dec < 3.0 else (1.0,)
    cb.ax.yaxis.set_major_locator(LogLocator(base=10, subs=subs, numticks=30))
    cb.ax.yaxis.set_major_formatter(FuncFormatter(_sci))
    cb.ax.yaxis.set_minor_formatter(NullFormatter())


def _discrete_colours(values):
    vals = sorted({round(v, 12) for v in values if v is not None and math.isfinite(v)})
    cmap = plt.get_cmap("plasma")
    if len(vals) == 1:
        return {vals[0]: cmap(0.1)}
    return {v: cmap(0.05 + 0.8 * i / (len(vals) - 1)) for i, v in enumerate(vals)}


class Style:
    """Colour by g (or by Omega/2pi, key "hz"), marker by k_n: one colour per value, no colour bar."""

    def __init__(self, units, key="g"):
        self.key = key
        self.colours = _discrete_colours([self.number(u) for u in units])
        kns = sorted({round(u.run.k_n, 9) for u in units if math.isfinite(u.run.k_n)})
        self.markers = {k: MARKERS[i % len(MARKERS)] for i, k in enumerate(kns)}

    def number(self, u):
        return u.run.g if self.key == "g" else u.run.rotation_hz

    def colour(self, u):
        v = self.number(u)
        return self.colours.get(round(v, 12), "0.4") if math.isfinite(v) else "0.4"

    def marker(self, u):
        return self.markers.get(round(u.run.k_n, 9), "o") if math.isfinite(u.run.k_n) else "o"

    def handles(self):
        name, unit = ("g", "m/s²") if self.key == "g" else ("Ω/2π", "1/s")
        hs = [Line2D([], [], ls="none", marker="o", ms=6, color=c, label=f"{name} = {v:g} {unit}")
              for v, c in self.colours.items()]
        hs += [Line2D([], [], ls="none", marker=m, ms=6, color="0.3", label=f"k_n = {k:g} N/m")
               for k, m in self.markers.items()]
        return hs


def _unit_errors(rd, name, bars):
    """(error array or None, its label) of a unit's field: an ensemble's ensemble error (bars
    "ensemble") or the time error of its mean (bars "time"); a single run's time error."""
    if rd.replicas > 1 and bars == "ensemble":
        return rd.err(name), f"error bars: ensemble error over {rd.replicas} replicas"
    if rd.replicas > 1:
        return rd.bins.get(name + "_time_stderr"), f"error bars: time error ({rd.replicas} replicas' mean)"
    return rd.err(name), "error bars: time error (one run)"


def _error_bars(ax, units, xname, yname, bars, keep=None, xerr=True):
    """Error bars (of y, and of x where the data have them) under the markers of the units'
    bins, labelled by their kind: an ensemble's ensemble error over its N replicas (bars
    "ensemble", the default: the error that covers the packing-to-packing spread) or the time
    error of its mean (bars "time"); a single run's time error. keep(rd): which of a unit's bins
    the plot shows (a mask, or None for all)."""
    seen = set()
    for rd in units:
        x, y = rd.col(xname), rd.col(yname)
        e, label = _unit_errors(rd, yname, bars)
        ex = _unit_errors(rd, xname, bars)[0] if xerr else None
        if e is None or x is None or y is None:
            continue
        m = np.isfinite(x) & np.isfinite(y) & np.isfinite(e)
        if keep is not None:
            k = keep(rd)
            if k is not None:
                m &= k
        if m.any():
            xe = np.where(np.isfinite(ex[m]), ex[m], 0.0) if ex is not None else None
            ax.errorbar(x[m], y[m], yerr=e[m], xerr=xe, fmt="none", elinewidth=0.7, alpha=0.7, zorder=1,
                        ecolor="k" if rd.replicas > 1 else "0.55", label=None if label in seen else label)
            seen.add(label)


def _points(ax, units, xname, yname, style, keep=None, filled=True):
    """The units' bins as markers (colour and marker by style; open: not fitted). Returns how
    many of them have no stated error of y (sbdem's NaN: blocking could not trust it), which
    the fits leave out."""
    n = 0
    for rd in units:
        x, y = rd.col(xname), rd.col(yname)
        if x is None or y is None:
            continue
        m = np.isfinite(x) & np.isfinite(y)
        if keep is not None:
            k = keep(rd)
            if k is not None:
                m &= k
        if m.any():
            c = style.colour(rd)
            ax.plot(x[m], y[m], ls="none", marker=style.marker(rd), ms=4.5, mec=c, mfc=c if filled else "none",
                    mew=0.9, zorder=3)
            e = rd.err(yname)
            n += int((m & ~np.isfinite(e)).sum()) if e is not None else 0
    return n


def _unstated_note(n):
    return Line2D([], [], ls="none", label=f"{n} bins without a stated error (no bar; the report says how each fit treats them)") \
        if n else None


def _fit_label(f):
    quality = f"χ²_red {f.chi2_red:.3g}" if f.weighted else "unweighted"
    return f"fit: {f.formula}\n({quality}, {f.n} points)"


def _not_drawn(f, what="fit"):
    """A legend line that says why a law's curve is not drawn."""
    if f is None:
        return None
    if not f.ok:
        text = f"{what} not done: {f.message}"
    else:
        text = f"{what} not drawn: {', '.join(f.weak())} not constrained by these data"
    import textwrap
    return Line2D([], [], ls="none", label="\n".join(textwrap.wrap(text, 42)))


def _legend(ax, style, extra=()):
    h, _ = ax.get_legend_handles_labels()
    hs = (style.handles() if style else []) + h + [e for e in extra if e is not None]
    if hs:
        ax.legend(handles=hs, loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=7.5, frameon=False,
                  borderaxespad=0.0, handletextpad=0.4)


def _placeholder(path, made, why):
    fig, ax = plt.subplots(figsize=(6, 4.5))
    _no_data(ax, f"plot failed: {why}"[:120])
    _save(fig, path, made)


NICE = {"mu": "μ", "p_star": "p*", "nu": "ν", "F_dev": "F_dev", "stress_shape": "stress shape factor",
        "fabric_shape": "fabric shape factor"}
LABEL = {"p_star": "p* = p d / k_n", "mu": "μ = τ / p", "nu": "ν (volume fraction)",
         "F_dev": "F_dev (fabric anisotropy)",
         "I": "I = γ̇ d / √(p/ρ)", "stress_shape": "stress shape factor σ₂/σ₁ (deviator)",
         "fabric_shape": "fabric shape factor F₂/F₁ (deviator)"}


def plot_all(out, rds, qs, rh, across, mode, made, notes, bars="ensemble", shown=None):
    """Every plot of SPEC 6 (rds: the units of the fits, an ensemble in place of its replicas;
    shown: dilute units drawn open beside them, not fitted); a plot that fails is replaced by a
    placeholder and noted."""
    shown = shown or {}
    used = [rd for rd in rds if rd.n]
    qs_used = [rd for rd in qs if rd.n]
    rh_used = [rd for rd in rh if rd.n]
    qs_open = [rd for rd in shown.get("qs", []) if rd.n]
    rh_open = [rd for rd in shown.get("rh", []) if rd.n]
    cut = "γ̇ > 10 Ω/2π" if mode == "quasistatic" else "γ̇ > Ω/2π"
    g_style = Style(used)
    plural = lambda k, w: f"{k} {w}{'' if k == 1 else 's'}"  # noqa: E731

    def tau_vs_p(fig, ax):
        if not used:
            return _no_data(ax)
        p, tau, gd = pooled(used, "p"), pooled(used, "tau"), pooled(used, "gammadot")
        _error_bars(ax, used, "p", "tau", bars)
        fin = np.isfinite(gd) & (gd > 0)
        if fin.any() and gd[fin].max() > 1.05 * gd[fin].min():
            sc = ax.scatter(p[fin], tau[fin], c=gd[fin], s=14, cmap="viridis", zorder=3,
                            norm=LogNorm(vmin=gd[fin].min(), vmax=gd[fin].max()))
            cb = fig.colorbar(sc, ax=ax, label="γ̇ [1/s]", pad=0.02)
            _log_colorbar(cb, gd[fin])
        else:
            ax.scatter(p, tau, s=14, color="C0", zorder=3,
                       label=f"γ̇ = {gd[fin][0]:.3g} 1/s" if fin.any() else None)
        for rd in used:
            f = rd.fits.get("origin_line")
            if f and f.drawable:
                pmax = np.nanmax(rd.col("p"))
                ax.plot([0, pmax], [0, f.value("mu_0global") * pmax], lw=0.7, color="0.4", alpha=0.8)
        ax.plot([], [], lw=0.7, color="0.4", label="τ = μ_0global p, per run")
        ax.set_xlim(left=0)
        ax.set_ylim(bottom=0)
        ax.set_xlabel("p [Pa]")
        ax.set_ylabel("τ [Pa]")
        ax.set_title(f"τ against p: {len(p)} shear-band bins ({cut}) of {plural(len(used), 'run')}, "
                     f"coloured by γ̇", fontsize=9)
        ax.legend(fontsize=7.5, loc="upper left")

    def mu_vs_kappa(fig, ax):
        ax.set_xlabel("κ = m g / (k_n d)")
        ax.set_ylabel("μ_0global (τ = μ_0global p per run)")
        ok = lambda rd: rd.fits["origin_line"].ok and np.isfinite(rd.run.kappa) and rd.run.kappa > 0  # noqa: E731
        pts = [rd for rd in qs_used + qs_open if ok(rd)]
        others = [rd for rd in used if ok(rd) and rd not in pts]
        title = f"μ_0global against κ: {plural(len(qs_used), 'quasi-static run')}"
        if qs_open:
            title += f", open: {plural(len(qs_open), 'dilute run')} (not in the κ law)"
        if others:
            title += f"; {plural(len(others), 'rate row')} not shown"
        _title(ax, title + "\nerror bars: each run's fit error (its bins' errors, scaled by √χ²_red where > 1)")
        if not pts:
            return _no_data(ax, "no quasi-static run with a per-run fit")
        for rd in pts:
            f = rd.fits["origin_line"]
            c = g_style.colour(rd)
            ax.errorbar([rd.run.kappa], [f.value("mu_0global")], yerr=[f.error("mu_0global")], fmt=g_style.marker(rd),
                        ms=5.5, color=c, mfc="none" if rd.dilute else c, capsize=2.5, elinewidth=0.8)
        f = across.get("mu_kappa")
        ks = [rd.run.kappa for rd in pts]
        extra = []
        if f is not None and f.drawable:
            k = np.geomspace(min(ks) / 1.5, max(ks) * 1.5, 200)
            ax.plot(k, f.model(k), "k-", lw=1.1, label=_fit_label(f))
        else:
            extra.append(_not_drawn(f, "κ law"))
        _log_axis(ax, "x", ks)
        _legend(ax, g_style, extra)

    def scatter_vs(xname, yname, fit, logx, transform=None, fit_name="fit"):
        def draw(fig, ax):
            ax.set_xlabel(LABEL.get(xname, xname))
            ax.set_ylabel(LABEL.get(yname, yname))
            units = qs_used + qs_open
            x, y = pooled(units, xname), pooled(units, yname)
            m = np.isfinite(x) & np.isfinite(y) & ((x > 0) if logx else True)
            title = (f"{NICE.get(yname, yname)} against {NICE.get(xname, xname)}: shear-band bins ({cut}) of "
                     f"{plural(len(qs_used), 'quasi-static run')}")
            if qs_open:
                title += f"\nopen markers: {plural(len(qs_open), 'dilute run')} (not fitted)"
            _title(ax, title)
            if not m.any():
                return _no_data(ax, f"no {yname} in the selected bins" if len(y) else "no selected bins")
            pos = (lambda rd: rd.col(xname) > 0) if logx else None
            _error_bars(ax, units, xname, yname, bars, pos)
            unstated = _points(ax, qs_used, xname, yname, g_style, pos)
            _points(ax, qs_open, xname, yname, g_style, pos, filled=False)
            extra = [_unstated_note(unstated)]
            if fit is not None and fit.drawable:
                lo, hi = x[m].min(), x[m].max()
                xx = np.geomspace(lo, hi, 200) if logx else np.linspace(lo, hi, 200)
                yy = transform(xx, fit) if transform else fit.model(xx)
                ax.plot(xx, yy, "k-", lw=1.2, label=_fit_label(fit), zorder=4)
            elif fit is not None:
                extra.append(_not_drawn(fit, fit_name))
            if logx:
                _log_axis(ax, "x", x[m])
            _legend(ax, g_style, extra)
        return draw

    hz_style = Style(rh_used + rh_open, key="hz")
    win = across.get("fdev_I_window_range")

    def vs_I(yname, fkeys):
        def draw(fig, ax):
            ax.set_xlabel(LABEL["I"])
            ax.set_ylabel(LABEL.get(yname, yname))
            units = rh_used + rh_open
            keep = lambda rd: rd.col("I") > 0  # noqa: E731
            if fkeys[0] == "fdev_I" and win:
                def keep(rd):
                    ps = rd.col("p_star")
                    return (rd.col("I") > 0) & (ps >= win[0]) & (ps <= win[1])
                title = (f"F_dev against I at fixed pressure (p* in [{win[0]:.3g}, {win[1]:.3g}]): shear-band "
                         f"bins ({cut}) of the {plural(len(rh_used), 'rheology run')}")
            else:
                title = (f"{NICE.get(yname, yname)} against I: shear-band bins ({cut}) of the "
                         f"{plural(len(rh_used), 'rheology run')}")
            if rh_open:
                title += f"\nopen markers: {plural(len(rh_open), 'dilute run')} (not fitted)"
            _title(ax, title)
            xs = [rd.col("I")[keep(rd)] for rd in units if rd.n]
            ys = [rd.col(yname)[keep(rd)] for rd in units if rd.n]
            x = np.concatenate(xs) if xs else np.array([])
            y = np.concatenate(ys) if ys else np.array([])
            m = np.isfinite(x) & np.isfinite(y)
            if not m.any():
                return _no_data(ax)
            _error_bars(ax, units, "I", yname, bars, keep)
            unstated = _points(ax, rh_used, "I", yname, hz_style, keep)
            _points(ax, rh_open, "I", yname, hz_style, keep, filled=False)
            extra = [_unstated_note(unstated)]
            for k, style in zip(fkeys, ("k-", "r--")):
                f = across.get(k)
                if f is None or not f.drawable:
                    extra.append(_not_drawn(f, {"mu_I": "μ(I)", "mu_log": "log law", "fdev_I": "F_dev(I)"}[k]))
                    continue
                lo = x[m].min()
                hi = min(f.value("I*"), x[m].max()) if k == "mu_log" else x[m].max()
                if hi > lo:
                    xx = np.geomspace(lo, hi, 200)
                    ax.plot(xx, f.model(xx), style, lw=1.2, label=_fit_label(f), zorder=4)
            _log_axis(ax, "x", x[m])
            _legend(ax, hz_style, extra)
        return draw

    plots = [
        ("tau_vs_p.png", tau_vs_p),
        ("mu_vs_kappa.png", mu_vs_kappa),
        ("mu_vs_pstar.png", scatter_vs("p_star", "mu", across.get("mu_pstar"), True, fit_name="μ(p*)")),
        # packing: p* = a* (nu - nu_c) drawn as nu = nu_c + p*/a*
        ("nu_vs_pstar.png", scatter_vs("p_star", "nu", across.get("packing"), True,
                                       transform=lambda ps, f: f.value("nu_c") + ps / f.value("a*"),
                                       fit_name="packing")),
        ("fdev_vs_pstar.png", scatter_vs("p_star", "F_dev", across.get("fdev_pstar"), True, fit_name="F_dev(p*)")),
        ("mu_vs_fdev.png", scatter_vs("F_dev", "mu", across.get("mu_fdev"), False, fit_name="μ(F_dev)")),
        ("mu_vs_I.png", vs_I("mu", ("mu_I", "mu_log"))),
        ("fdev_vs_I.png", vs_I("F_dev", ("fdev_I",))),
        ("stress_shape_vs_pstar.png", scatter_vs("p_star", "stress_shape", None, True)),
        ("fabric_shape_vs_pstar.png", scatter_vs("p_star", "fabric_shape", None, True)),
    ]
    for name, draw in plots:
        field = name.split("_vs_")[0]
        if field in ("stress_shape", "fabric_shape") and not np.isfinite(pooled(qs_used + qs_open, field)).any():
            notes.append(f"{name}: not drawn, the selected bins have no {field} (fields.h5 before the shape "
                         f"factors, or a bins.csv without them)")
            continue
        fig, ax = plt.subplots(figsize=(6.2, 4.4))
        try:
            draw(fig, ax)
            _save(fig, out / name, made)
        except Exception as e:  # a plot must never cost the report
            plt.close(fig)
            notes.append(f"{name}: plot failed ({type(e).__name__}: {e})")
            _placeholder(out / name, made, str(e))


def plot_map(path, rd, made):
    """Maps of one run: bins that are not bulk (invalid, or valid but alone in their row) blank."""
    run = rd.run
    fig, axes = plt.subplots(2, 2, figsize=(10, 6.5), sharex=True, sharey=True, layout="constrained")
    re_, ze_ = run.r_edges * 1e3, run.z_edges * 1e3
    bulk = getattr(rd, "bulk", None)
    if bulk is None:
        bulk = np.asarray(run.valid, bool)

    def field(name):
        a = run.get(name)
        if a is not None:
            a = a.copy()
            a[~bulk] = np.nan
        return a

    gd = field("gammadot")
    R, Z = np.meshgrid(run.r * 1e3, run.z * 1e3, indexing="ij")
    panels = [("angular_velocity", "angular velocity / Ω", None), ("gammadot", "γ̇ [1/s]", "log"),
              ("p", "p [Pa]", None), ("mu", "μ = τ/p", None)]
    for ax, (name, label, scale) in zip(axes.ravel(), panels):
        a = field(name)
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
    fig.suptitle(f"{rd.name}: g {g4(run.g)} m/s², k_n {g4(run.k_n)} N/m, Ω/2π {g4(run.rotation_hz)} 1/s; "
                 f"red: γ̇ = {rd.gc:.3g} 1/s (band edge); blank: bins that are not bulk", fontsize=10)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    made.append(path)


# ---------------------------------------------------------------------------- report

def fit_rows(f):
    if not f.ok:
        return f"not done: {f.message}"
    parts = []
    if f.extra.get("left_out_error_not_stated"):
        parts.append(f"({f.extra['left_out_error_not_stated']} points without a stated error left out)")
    if f.extra.get("errors_not_used"):
        parts.append(f"({f.extra['errors_not_used']})")
    for k, v, e, c in zip(f.names, f.values, f.errors, f.constrained):
        t = f"{k} = {pm(v, e)}"
        if k in f.at_bound:
            t += " (on its physical bound)"
        if not c:
            t += f" **not constrained** ({f.reasons.get(k, '')})"
        parts.append(t)
    return "; ".join(parts)


def law_entry(f, study_names):
    """fits.json "laws" entry of a fit: its parameters under the study's names."""
    d = {"fit": f.law, "formula": f.formula, "done": f.ok, "message": f.message, "chi2_red": f.chi2_red,
         "n_points": f.n, "error_bars": f.error_bars, "error_scaling": f.error_scaling, "method": f.method,
         "drawn": f.drawable, "parameters": {}}
    for key in ("left_out_error_not_stated", "errors_not_used"):
        if key in f.extra:
            d[key] = f.extra[key]
    for study, name in study_names.items():
        if f.ok and name in f.names:
            i = f.names.index(name)
            d["parameters"][study] = {"value": f.values[i], "error": f.errors[i], "constrained": bool(f.constrained[i]),
                                      "at_bound": name in f.at_bound,
                                      **({"not_constrained_because": f.reasons[name]} if name in f.reasons else {})}
        else:
            d["parameters"][study] = {"value": None, "error": None, "constrained": False,
                                      "not_constrained_because": f.message or "fit not done"}
    if "y_errors_only" in f.extra:
        d["y_errors_only"] = {s: f.extra["y_errors_only"].get(n) for s, n in study_names.items()}
    return d


def laws_of(across):
    laws = {}
    for study, (key, names) in LAWS.items():
        f = across.get(key)
        if isinstance(f, fits.FitResult):
            laws[study] = law_entry(f, names)
    flat = {}
    for study, d in laws.items():
        for p, q in d["parameters"].items():
            flat[f"{study}.{p}"] = dict(q, chi2_red=d["chi2_red"], n_points=d["n_points"], error_bars=d["error_bars"],
                                        error_scaling=d["error_scaling"])
    return laws, flat


def write_report(out, root, mode, rds, qs, rh, across, notes, made, args):
    dense_nu = getattr(args, "dense_nu", DENSE_NU)
    L = []
    L.append(f"# Rheology report ({mode})")
    L.append("")
    L.append(f"Runs from `{root}`. Shear-band selection: valid bins with gammadot > gammadot_c, "
             f"gammadot_c = {'10 ' if mode == 'quasistatic' else ''}Omega/2pi, and nu >= {args.nu_min:g} "
             f"(fields.h5's valid flag leaves out the bins at the glued walls and the free surface; a valid bin "
             f"with no valid bin beside it in its row, a sliver between glued shells, is left out too: "
             f"{sum(rd.n_isolated for rd in rds)} such bins; bins left out for nu < {args.nu_min:g}: "
             f"{sum(rd.n_low_nu for rd in rds)}, per run in the column 'low ν').")
    L.append("")
    L.append(f"Dilute runs: {DILUTE_RULE.format(nu=dense_nu)}"
             + (" (--keep-dilute: kept in the rheology fits)." if getattr(args, "keep_dilute", False) else "."))
    L.append("")
    L.append("Fits: bounded least squares (tools/sbdem_tools/fits.py) within the physical bounds (frictions and "
             "fabric norms >= 0, exponents in (0, 20], a* > 0), with the errors of x and y both (effective "
             "variance: orthogonal distance regression for a line) where both exist; parameter errors are 1 sigma, "
             "scaled up by sqrt(chi2_red) when the scatter exceeds the stated errors. A parameter is **not "
             "constrained** when the covariance is singular, it ends on a limit of the fit, x spans less than "
             "a decade for a law in log x, its relative error exceeds 100 % (scales, exponents, slopes), or, "
             "for an offset, its error exceeds its value and the data's largest magnitude (or the law's shape is "
             "not constrained); such a law's curve is not drawn.")
    L.append("")
    L.append("## Runs")
    L.append("")
    L.append("| run | g [m/s²] | k_n [N/m] | Ω/2π [1/s] | κ | γ̇_c [1/s] | bins | low ν | ν (median) | I (median) | "
             "μ_0global | χ²_red | a* | ν_c | μ_iso | b | sets |")
    L.append("|" + "---|" * 17)
    for rd in rds:
        run = rd.run
        if not rd.n:
            L.append(f"| {rd.name} | {g4(run.g)} | {g4(run.k_n)} | {g4(run.rotation_hz)} | {g4(run.kappa)} | "
                     f"{g4(rd.gc)} | 0 | {rd.n_low_nu} | - | - | {rd.note or 'not analysed'} | | | | | | |")
            continue
        o, pk, mf = rd.fits["origin_line"], rd.fits["packing"], rd.fits["mu_fdev"]
        I = rd.col("I")
        Imed = float(np.nanmedian(I)) if np.isfinite(I).any() else math.nan
        sets = ",".join(s for s, c in (("qs", rd in qs), ("rh", rd in rh)) if c) or "-"
        if rd.dilute:
            sets = ("dilute" + (", rh" if rd in rh else "")) if rd.replica_of is None else sets
        if rd.replica_of is not None:
            sets = f"replica of {rd.replica_of}"
        elif rd.replicas > 1:
            sets += f"; ensemble of {rd.replicas} replicas"

        def cell(f, name):
            if not f.ok:
                return "n/a"
            return pm(f.value(name), f.error(name)) + ("" if f.is_constrained(name) else " (nc)")

        L.append(f"| {rd.name} | {g4(run.g)} | {g4(run.k_n)} | {g4(run.rotation_hz)} | {g4(run.kappa)} | "
                 f"{g4(rd.gc)} | {rd.n} | {rd.n_low_nu} | {g4(rd.nu_median)} | {g4(Imed)} | "
                 f"{cell(o, 'mu_0global') if o.ok else 'n/a: ' + o.message} | {g4(o.chi2_red)} | "
                 f"{cell(pk, 'a*')} | {cell(pk, 'nu_c')} | {cell(mf, 'mu_iso')} | {cell(mf, 'b')} | {sets} |")
    L.append("")
    L.append("Per-run fits: tau = mu_0global p through the origin; p* = a* (nu - nu_c); mu = mu_iso + b F_dev; "
             "error bars: each run's time errors (an ensemble's ensemble errors). (nc): not constrained by the "
             "run's bins (fits.json says why). n/a: not done (fits.json gives the reason). Sets: qs = quasi-static "
             "set, rh = rheology set (below), dilute = left out of the law fits.")
    L.append("")
    L.append("## Across runs")
    L.append("")
    L.append(f"Quasi-static set ({len(qs)} runs, Ω/2π ≤ {g4(across.get('qs_max_hz'))} 1/s, not dilute): "
             + (", ".join(rd.name for rd in qs) or "none"))
    L.append("")
    L.append(f"Rheology set ({len(rh)} runs{', all runs' if args.all_runs else ', the most common (g, k_n)'}"
             f"{'' if getattr(args, 'keep_dilute', False) else ', not dilute'}): "
             + (", ".join(rd.name for rd in rh) or "none"))
    L.append("")
    L.append("| law (fits.json) | fit | points | χ²_red | parameters | error bars | drawn |")
    L.append("|---|---|---|---|---|---|---|")
    for study, (k, _) in LAWS.items():
        f = across.get(k)
        if f is None:
            continue
        bars = (f"{f.error_bars}; {f.error_scaling}" if f.ok else "-")
        L.append(f"| {study} ({k}) | {f.formula} | {f.n} | {g4(f.chi2_red) if f.ok else '-'} | "
                 f"{fit_rows(f)}{(' — ' + f.message) if f.ok and f.message else ''} | {bars} | "
                 f"{'yes' if f.drawable else 'no'} |")
    L.append("")
    ys = [(study, across[k]) for study, (k, _) in LAWS.items()
          if isinstance(across.get(k), fits.FitResult) and "y_errors_only" in across[k].extra]
    if ys:
        L.append("Fitted with the errors of y alone (x taken as exact), for comparison: "
                 + "; ".join(f"{study}: " + ", ".join(f"{n} = {pm(v['value'], v['error'])}"
                                                      for n, v in f.extra["y_errors_only"].items())
                             for study, f in ys)
                 + ". Where these differ from the fits above by more than their errors, the noise of x matters and "
                   "the fit above (both errors) is the one to quote.")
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
    L.append("Each also as PDF beside it (same name, .pdf); maps PNG only.")
    L.append("")
    for p in made:
        rel = p.relative_to(out)
        L.append(f"- [{rel}]({rel})")
    L.append("")
    L.append("Files: `bins.csv` (every selected bin), `fits.json` (all fits, machine readable: `laws` and "
             "`parameters` under the study's names, `across` and `runs` as before).")
    (out / "report.md").write_text("\n".join(L) + "\n")


def write_csv(path, rds, qs, rh):
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(CSV_COLUMNS)
        for rd in rds:
            if not rd.n:
                continue
            run = rd.run
            cols = {"r_m": rd.col("r"), "z_m": rd.col("z")}
            for name, (key, ekey) in CSV_FIELDS.items():
                if name in ("r", "z"):
                    continue
                cols[key] = rd.col(name)
                if ekey:
                    cols[ekey] = rd.err(name)
            const = {"run": rd.name, "kappa": run.kappa, "g_m_s2": run.g, "k_n_N_m": run.k_n,
                     "rotation_hz": run.rotation_hz, "gammadot_c_1_s": rd.gc, "quasistatic_set": int(rd in qs),
                     "rheology_set": int(rd in rh), "replicas": rd.replicas, "dilute": int(rd.dilute)}
            for i in range(rd.n):
                row = []
                for c in CSV_COLUMNS:
                    if c in const:
                        v = const[c]
                    else:
                        a = cols.get(c)
                        v = a[i] if a is not None else ""
                    if isinstance(v, (float, np.floating)):
                        v = f"{v:.10g}" if math.isfinite(v) else ""
                    row.append(v)
                w.writerow(row)


# ---------------------------------------------------------------------------- main

class InputError(Exception):
    """Inputs that cannot be analysed honestly (a corrupt fields.h5, copies of one run, a
    bins.csv that cannot stand for its runs): exit 2 with this message."""


DILUTE_RULE = ("a run whose shear-band bins have a median nu below {nu:g} (about random loose packing: below it "
               "no lasting contact network carries the stress) is dilute: its per-run fits are reported and its "
               "points drawn open, but it is left out of every law fit")


def analyse(root, out, mode, args):
    notes = []
    if getattr(args, "from_bins", None):
        rds, ens, pairs = load_bins(Path(args.from_bins), mode, args, notes)
    else:
        rds, ens, pairs = load_units(root, mode, args, notes)
    units = [rd for rd in rds if rd.replica_of is None] + ens  # an ensemble in place of its replicas
    used = [rd for rd in units if rd.n]
    qs, rh, across, shown = fit_across(used, args)
    if not used:
        notes.append("no run had selected bins: every fit is reported as not done")
    for rd in used:
        if rd.dilute:
            notes.append(f"{rd.name}: dilute (median nu {rd.nu_median:.3f} < {getattr(args, 'dense_nu', DENSE_NU):g}): "
                         f"left out of the law fits")
    # outputs
    out.mkdir(parents=True, exist_ok=True)
    made = []
    plot_all(out, units, qs, rh, across, mode, made, notes, bars=args.error_bars, shown=shown)
    map_units = [] if getattr(args, "no_maps", False) else \
        [rd for rd in rds + ens if rd.run.ok and rd.run.get("gammadot") is not None]
    if map_units:
        (out / "maps").mkdir(exist_ok=True)
    for rd in map_units:
        try:
            plot_map(out / "maps" / f"{rd.name}.png", rd, made)
        except Exception as e:  # a broken map must not lose the report
            notes.append(f"{rd.name}: map not drawn: {e}")
            plt.close("all")
    if getattr(args, "from_bins", None):
        notes.append(f"made from {args.from_bins} (bins.csv of an earlier report; the runs' fields.h5 not at hand): "
                     f"no maps; fields the file lacks (the shape factors of older files) are not plotted")
    write_csv(out / "bins.csv", units, qs, rh)
    across["ensembles"] = ensembles(pairs)
    laws, flat = laws_of(across)
    fj = {"root": str(root), "mode": mode, "qs_max_hz": qs_max_of(across), "nu_min": args.nu_min,
          "dense_nu": getattr(args, "dense_nu", DENSE_NU),
          "dilute_rule": DILUTE_RULE.format(nu=getattr(args, "dense_nu", DENSE_NU)),
          "error_rule": ERROR_RULE, "constraint_rule": CONSTRAINT_RULE,
          "laws": laws, "parameters": flat,
          "runs": {rd.name: run_entry(rd, qs, rh) for rd in rds + ens},
          "across": {k: (v.as_dict() if isinstance(v, fits.FitResult) else v) for k, v in across.items()
                     if k != "fdev_I_window_range"}}
    (out / "fits.json").write_text(json.dumps(_finite(fj), indent=1) + "\n")
    write_report(out, root, mode, rds + ens, qs, rh, across, notes, made, args)
    return rds + ens, across, made


CONSTRAINT_RULE = ("a parameter is not constrained when the fit's covariance is singular or its error not finite, "
                   "it ends on a limit of the fit that is no physical bound, it is the scale or exponent of a law "
                   f"in log x and x spans less than {fits.MIN_DECADES:g} decade, a positive quantity's relative "
                   "error exceeds 100 %, or an offset's error exceeds both its value and the data's largest magnitude "
                   "(or the "
                   "law's shape is not constrained); a law with any parameter not constrained is not drawn")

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
         "bins": rd.n, "bins_low_nu": rd.n_low_nu, "bins_isolated": rd.n_isolated, "nu_median": rd.nu_median,
         "dilute": rd.dilute, "note": rd.note, "quasistatic_set": rd in qs,
         "rheology_set": rd in rh, "in_fits": rd.replica_of is None,
         "fits": {k: f.as_dict() for k, f in rd.fits.items()}}
    if rd.replicas > 1:
        e["replicas"] = rd.replicas
        e["members"] = [m.name for m in run.members]
    if rd.replica_of is not None:
        e["replica_of"] = rd.replica_of
    return e


def _unit_args(args):
    return getattr(args, "nu_min", 0.0), getattr(args, "dense_nu", DENSE_NU)


def load_units(root, mode, args, notes):
    """The runs of root as RunData, and their replica groups combined: (every run, the
    ensembles, [(ensemble, its members)]). Copies of one run, or a corrupt fields.h5, are an
    InputError."""
    nu_min, dense_nu = _unit_args(args)
    runs = [Run(d) for d in find_runs(root)]
    corrupt = [r.error for r in runs if r.corrupt]
    if corrupt:
        raise InputError("\n".join(corrupt))
    rds = [RunData(r, mode, nu_min, dense_nu) for r in runs]
    by_run = {id(rd.run): rd for rd in rds}
    ens, pairs, names = [], [], {r.name for r in runs}
    for members in replica_groups(runs):
        refuse_duplicates(members)
        name = ensemble_name(members, names)
        names.add(name)
        e = RunData(Ensemble(name, members), mode, nu_min, dense_nu)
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


NEEDED_COLUMNS = ("run", "r_m", "z_m", "p_Pa", "tau_Pa", "mu", "nu", "gammadot_1_s", "kappa", "g_m_s2", "k_n_N_m",
                  "rotation_hz", "gammadot_c_1_s")


def load_bins(path, mode, args, notes):
    """The units of a bins.csv (--from-bins), one per run name in the file's order."""
    nu_min, dense_nu = _unit_args(args)
    try:
        with open(path, newline="") as fh:
            rows = list(csv.DictReader(fh))
    except OSError as e:
        raise InputError(f"{path}: {e}")
    if not rows:
        raise InputError(f"{path}: no bins")
    lack = [c for c in NEEDED_COLUMNS if c not in rows[0]]
    if lack:
        raise InputError(f"{path}: not a bins.csv of tools/rheology.py (no column {', '.join(lack)})")
    groups = {}
    for r in rows:
        groups.setdefault(r["run"], []).append(r)
    rds = []
    for name, rs in groups.items():
        run = BinsRun(name, rs[0], path)
        if run.gammadot_c(mode) < run.gammadot_c_file * (1 - 1e-9):
            raise InputError(f"{path}: run {name} holds the bins with gammadot > {run.gammadot_c_file:.3g} 1/s only; "
                             f"the {mode} selection needs gammadot > {run.gammadot_c(mode):.3g} 1/s (make it from "
                             f"a --mode rheology bins.csv)")
        rd = RunData(run, mode, nu_min, dense_nu, rows=rs)
        if rd.n:
            rd.fit()
        elif rd.note:
            notes.append(f"{rd.name}: {rd.note}")
        rds.append(rd)
    return rds, [], []


def fit_across(used, args):
    """The quasi-static and rheology sets of the units used, the across-run fits, and the dilute
    units shown beside each set (open markers, not fitted)."""
    keep_dilute = getattr(args, "keep_dilute", False)
    qs_max = args.qs_max_hz if args.qs_max_hz is not None else most_common([rd.run.rotation_hz for rd in used])
    at_qs = [rd for rd in used if qs_max is not None and rd.run.rotation_hz <= qs_max * (1 + 1e-9)]
    qs = [rd for rd in at_qs if not rd.dilute]
    if args.all_runs:
        family = list(used)
    else:
        combo = Counter((round(rd.run.g, 9), round(rd.run.k_n, 9)) for rd in used).most_common(1)
        family = [rd for rd in used if combo and (round(rd.run.g, 9), round(rd.run.k_n, 9)) == combo[0][0]]
    rh = [rd for rd in family if keep_dilute or not rd.dilute]
    shown = {"qs": [rd for rd in at_qs if rd.dilute], "rh": [rd for rd in family if rd not in rh]}
    across = {"qs_max_hz": qs_max}
    across["mu_kappa"] = fit_mu_kappa(qs)
    # pooled quasi-static laws
    bars = bars_of(qs)
    across["mu_pstar"] = fits.fit_mu_pstar(pooled(qs, "p_star"), pooled(qs, "mu"), pooled_err(qs, "mu"),
                                           sigma_p_star=pooled_err(qs, "p_star"), error_bars=bars)
    across["packing"] = fits.fit_packing(pooled(qs, "nu"), pooled(qs, "p_star"), pooled_err(qs, "p_star"),
                                         pooled_err(qs, "nu"), error_bars=bars)
    across["fdev_pstar"] = fits.fit_fdev_pstar(pooled(qs, "p_star"), pooled(qs, "F_dev"), pooled_err(qs, "F_dev"),
                                               sigma_p_star=pooled_err(qs, "p_star"), error_bars=bars)
    across["mu_fdev"] = fits.fit_mu_fdev(pooled(qs, "F_dev"), pooled(qs, "mu"), pooled_err(qs, "mu"),
                                         pooled_err(qs, "F_dev"), error_bars=bars)
    fit_rheology(rh, args, across)
    return qs, rh, across, shown


def fit_mu_kappa(qs):
    """mu_0global(kappa) over the quasi-static units' per-run fits (at least 4 distinct kappa)."""
    pts = [(rd.run.kappa, rd.fits["origin_line"].value("mu_0global"), rd.fits["origin_line"].error("mu_0global"))
           for rd in qs if rd.fits["origin_line"].ok]
    distinct = len({round(math.log10(t[0]), 6) for t in pts if t[0] > 0})
    bars = ("each run's fit error of mu_0global (from its bins' " + bars_of(qs) + ", scaled by sqrt(chi2_red) of "
            "that run's fit where > 1)")
    if distinct < 4:
        f = fits.fit_mu_kappa([], [])
        f.n = len(pts)
        f.message = f"too few distinct kappa ({distinct} < 4) among the quasi-static runs"
    else:
        f = fits.fit_mu_kappa([t[0] for t in pts], [t[1] for t in pts], [t[2] for t in pts], error_bars=bars)
    f.extra["runs"] = [rd.name for rd in qs if rd.fits["origin_line"].ok]
    return f


def fit_rheology(rh, args, across):
    """mu(I), the log law below I* and F_dev(I) at fixed pressure over the rheology set."""
    I, mu, smu, sI = pooled(rh, "I"), pooled(rh, "mu"), pooled_err(rh, "mu"), pooled_err(rh, "I")
    bars = bars_of(rh)
    across["mu_I"] = fits.fit_mu_I(I, mu, smu, sigma_I=sI, error_bars=bars)
    # the log law holds mu_0 of the saturating fit: only when that fit constrains it
    mu0 = across["mu_I"].value("mu_0") if across["mu_I"].is_constrained("mu_0") else None
    across["mu_log"] = fits.fit_mu_log(I, mu, mu0, smu, I_max=args.I_star_max, error_bars=bars)
    ps = pooled(rh, "p_star")
    fd, sfd = pooled(rh, "F_dev"), pooled_err(rh, "F_dev")
    good = np.isfinite(ps) & (ps > 0)
    if good.any():
        med = float(np.median(ps[good]))
        lo, hi = med / args.fdev_p_window, med * args.fdev_p_window
        win = good & (ps >= lo) & (ps <= hi)
        across["fdev_I"] = fits.fit_fdev_I(I[win], fd[win], sfd[win] if sfd is not None else None,
                                           sigma_I=sI[win] if sI is not None else None, error_bars=bars)
        across["fdev_I_window"] = f"[{lo:.3g}, {hi:.3g}]"
        across["fdev_I_window_range"] = (lo, hi)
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
    ap.add_argument("sweep_out_dir", nargs="?",
                    help="a sweep's output root (or a folder of runs, or one run directory)")
    ap.add_argument("--out", help="report directory (default SWEEP_OUT_DIR/report_MODE)")
    ap.add_argument("--from-bins", metavar="BINS.csv",
                    help="make the report from a bins.csv of an earlier report instead of the runs' fields.h5 "
                         "(needs --out)")
    ap.add_argument("--mode", choices=("quasistatic", "rheology"), default="quasistatic",
                    help="shear-band threshold: 10 Omega/2pi (quasistatic) or Omega/2pi (rheology)")
    ap.add_argument("--qs-max-hz", type=float, help="quasi-static set: runs with Omega/2pi at most this "
                                                    "(default: the most common rate, the lowest of those tied)")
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
    ap.add_argument("--dense-nu", type=float, default=DENSE_NU,
                    help=f"a run whose shear-band bins have a median nu below this is dilute and left out of the "
                         f"law fits (default {DENSE_NU:g}, about random loose packing)")
    ap.add_argument("--keep-dilute", action="store_true",
                    help="keep dilute runs in the rheology fits (mu(I), F_dev(I))")
    ap.add_argument("--no-maps", action="store_true", help="leave out the maps of every run (they take the time)")
    args = ap.parse_args(argv)
    if args.from_bins:
        src = Path(args.from_bins)
        if not src.is_file():
            print(f"tools/rheology.py: error: {src}: no such file", file=sys.stderr)
            return 2
        if not args.out:
            print("tools/rheology.py: error: --from-bins needs --out (the file's own report is not overwritten)",
                  file=sys.stderr)
            return 2
        root = src
    else:
        if not args.sweep_out_dir:
            print("tools/rheology.py: error: give SWEEP_OUT_DIR or --from-bins BINS.csv", file=sys.stderr)
            return 2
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
    single = [rd for rd in rds if rd.replicas == 1 or args.from_bins]
    n_ens = len(rds) - len(single)
    n_ok = sum(1 for rd in single if rd.n)
    n_fit = sum(1 for k, f in across.items() if isinstance(f, fits.FitResult) and f.ok)
    n_all = sum(1 for f in across.values() if isinstance(f, fits.FitResult))
    n_drawn = sum(1 for f in across.values() if isinstance(f, fits.FitResult) and f.drawable)
    n_dilute = sum(1 for rd in rds if rd.dilute and rd.replica_of is None)
    print(f"tools/rheology.py: {len(single)} run(s), {n_ok} with shear-band bins"
          + (f", {n_ens} replica ensemble(s)" if n_ens else "") + (f", {n_dilute} dilute" if n_dilute else "")
          + f"; {n_fit}/{n_all} across-run fits done, {n_drawn} constrained and drawn; "
          f"report {out / 'report.md'}, {len(made)} plots")
    return 0 if n_ok else 1


if __name__ == "__main__":
    sys.exit(main())
