"""The laws of SPEC section 6, fitted with parameter uncertainties that say what the data fix.

Method. Every law is a bounded least-squares fit (scipy.optimize.least_squares, trust-region
reflective) of y(x) with the 1-sigma errors s_y of y and, where the data have them, s_x of x
(the NAME_stderr fields of fields.h5: nu and p*, F_dev and mu, I and mu all carry errors).
With errors in x the residual of a point is the effective-variance one,
    (y - f(x)) / sqrt(s_y^2 + (f'(x) s_x)^2),
which for a straight line is exactly what orthogonal distance regression minimises, and for a
curve its linearisation; it removes the bias of a fit of y alone on noisy x (regression
dilution). The covariance is (J^T J)^-1 of those residuals at the optimum. Reported errors are
1 sigma: that covariance with the stated errors, scaled up by the reduced chi-square when it
exceeds 1 (the bins scatter more than their stated errors: the Birge ratio); without any error
the fit is unweighted and the covariance is scaled by the residuals. Each FitResult says which
(error_scaling) and what the data's error bars are (error_bars, given by the caller: the time
error of one run, an ensemble error over N replicas, ...). Scale parameters (kappa_0, p*_sigma,
p*_F, I_0, I*) are fitted as logarithms (positive, they span decades) and reported with
err(X) = X err(ln X).

Physical bounds are bounds of the fit: frictions mu_r, mu_0, mu_2, mu_iso, mu_0global >= 0;
fabric norms F_r, F_0, F_2 >= 0; exponents alpha, beta1, beta2 in (0, 20]; a* > 0;
0 < nu_c < 1. A parameter that ends on a physical bound is reported at_bound (its value is the
bound; the unbounded optimum lies beyond it).

Constrained or not (per parameter; FitResult.constrained, reasons): a parameter is NOT
constrained by the data when
  - the covariance is singular (J^T J not invertible: some combination is not fixed), or its
    error is not finite;
  - it ends on a limit of the fit that is no physical bound (an exponent at 1e-3 or 20, the
    saturation scale I_0 seven e-folds beyond the data);
  - it is the scale or the exponent of a law in log x (power law, saturating law) and x spans
    less than one decade (MIN_DECADES): such data cannot tell a power from a straight line;
  - a positive quantity (scale, exponent, slope) has a relative error above 100 %;
  - an offset (mu_r, nu_c, mu_iso, F_r, mu_0, mu_2) has an error larger than both its value and
    the largest magnitude of the data in that variable (it could be anything the data could
    be), or it is a plateau or limit of a law in log x whose shape (scale, exponent) is not
    constrained (it is then an extrapolation along that shape).
A fit with any parameter not constrained is not drawn (FitResult.drawable) and its report says
which and why. For the laws with errors in x the fit with the errors of y alone is kept beside
it (extra["y_errors_only"]), so a reader sees how much the method matters.

Points whose stated error is not finite (sbdem writes NaN where blocking cannot trust an
error) are left out of a weighted fit and counted (extra["left_out_error_not_stated"]).

Each fit returns a FitResult; one that cannot be done (too few points, no spread, no
convergence) has ok = False and a message, and never raises.

Laws (function names):
  fit_origin_line      tau = mu_0global p
  fit_mu_kappa         mu_0global(kappa) = mu_r - (kappa/kappa_0)^alpha
  fit_mu_pstar         mu(p*) = mu_r - (p*/p*_sigma)^beta1
  fit_packing          p* = a* (nu - nu_c)
  fit_fdev_pstar       F_dev(p*) = F_r - (p*/p*_F)^beta2
  fit_mu_fdev          mu = mu_iso + b F_dev
  fit_mu_I             mu(I) = mu_0 + (mu_2 - mu_0)/(1 + I_0/I)
  fit_fdev_I           F_dev(I) = F_0 + (F_2 - F_0)/(1 + I_0F/I)
  fit_mu_log           below I*: mu = mu_0 [1 - alpha ln(I/I*)] (mu_0 given)
"""
from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import least_squares

MIN_DECADES = 1.0        # a law in log x needs x over at least this many decades
SINGULAR_RCOND = 1e-7    # J's (columns normalised) smallest singular value below this times its largest
EXPONENT_LIMITS = (1e-3, 20.0)  # the fit's limits of an exponent (positive; not physical beyond)
SATURATION_REACH = 7.0   # the saturation scale within this many e-folds of the data's range
MAX_UNSTATED_SHARE = 0.25  # an error array with more points NaN than this is not used (see _stated_or_none)


@dataclass
class Par:
    """How one parameter is fitted and judged.
    kind: "offset" (judged against |value| and `scale`) or "positive" (relative error);
    scale: the largest |data| in the offset's variable; log: fitted as ln X; lo/hi: bounds of
    the fitted value (of ln X if log);
    physical_lo/physical_hi: whether a bound is physical (at_bound) or only the fit's limit
    (ending there: not constrained); span: needs x over MIN_DECADES decades."""
    name: str
    kind: str = "positive"
    scale: float = math.nan
    log: bool = False
    lo: float = -np.inf
    hi: float = np.inf
    physical_lo: bool = True
    physical_hi: bool = True
    span: bool = False


@dataclass
class FitResult:
    law: str                      # short id, e.g. "mu_pstar"
    formula: str                  # human readable
    names: list                   # parameter names
    values: list = field(default_factory=list)
    errors: list = field(default_factory=list)
    n: int = 0                    # data points used
    chi2_red: float = math.nan
    ok: bool = False
    message: str = ""
    weighted: bool = False
    extra: dict = field(default_factory=dict)  # fixed parameters, ranges, the fit with y errors only
    model: object = None          # callable y(x) with the fitted parameters, when ok
    constrained: list = field(default_factory=list)  # per parameter: fixed by the data
    reasons: dict = field(default_factory=dict)      # name -> why it is not constrained
    at_bound: list = field(default_factory=list)     # names that ended on a physical bound
    error_bars: str = ""          # what the data's error bars contain (the caller says)
    error_scaling: str = ""       # how the parameter errors were obtained from them
    method: str = ""

    def value(self, name):
        return self.values[self.names.index(name)] if self.ok else math.nan

    def error(self, name):
        return self.errors[self.names.index(name)] if self.ok else math.nan

    def is_constrained(self, name):
        return bool(self.ok and self.constrained and self.constrained[self.names.index(name)])

    def weak(self):
        """Parameters the data do not constrain (see the module's rules)."""
        if not self.ok:
            return []
        return [k for k, c in zip(self.names, self.constrained) if not c]

    @property
    def drawable(self):
        """Done and every parameter constrained: the curve may be drawn."""
        return self.ok and bool(self.constrained) and all(self.constrained)

    def as_dict(self):
        d = {"law": self.law, "formula": self.formula, "ok": self.ok, "n": self.n, "message": self.message,
             "chi2_red": self.chi2_red, "weighted": self.weighted, "method": self.method,
             "error_bars": self.error_bars, "error_scaling": self.error_scaling}
        if self.ok:
            d["parameters"] = {k: {"value": v, "error": e, "constrained": bool(c),
                                   "at_bound": k in self.at_bound,
                                   **({"not_constrained_because": self.reasons[k]} if k in self.reasons else {})}
                               for k, v, e, c in zip(self.names, self.values, self.errors, self.constrained)}
            d["weakly_constrained"] = self.weak()
            d["drawn"] = self.drawable
        d.update(self.extra)
        return d


def _failed(law, formula, names, n, msg):
    return FitResult(law, formula, list(names), n=n, ok=False, message=msg)


def _positive_errors(s):
    """A zero stderr (one block, a constant field) is not infinitely precise: it gets the
    smallest positive error of the set; None when none is positive."""
    good = s > 0
    if not np.any(good):
        return None
    return np.where(good, s, np.min(s[good]))


def _clean(x, y, sigma, positive_x=False, sigma_x=None):
    """Finite points (x > 0 if positive_x) with finite errors -> (x, y, s_y, s_x); an error array
    of the wrong shape or nowhere positive becomes None."""
    x = np.asarray(x, dtype=float).ravel()
    y = np.asarray(y, dtype=float).ravel()

    def arr(a):
        if a is None:
            return None
        a = np.asarray(a, dtype=float).ravel()
        return a if a.shape == x.shape else None

    s, sx = arr(sigma), arr(sigma_x)
    if x.shape != y.shape:
        return np.array([]), np.array([]), None, None
    m = np.isfinite(x) & np.isfinite(y)
    if positive_x:
        m &= x > 0
    s, sx = _stated_or_none(s, m), _stated_or_none(sx, m)
    for a in (s, sx):
        if a is not None:
            m &= np.isfinite(a)
    x, y = x[m], y[m]
    s = _positive_errors(s[m]) if s is not None else None
    sx = _positive_errors(sx[m]) if sx is not None else None
    return x, y, s, sx


def _stated_or_none(a, m):
    """An error array is used only where it is stated for most of the points (m: finite x, y):
    with more than MAX_UNSTATED_SHARE of them NaN (sbdem's verdict where blocking finds no
    plateau, e.g. nu's quenched structure) leaving those points out would bias the fit to the
    few bins that happen to have a plateau, so the axis is fitted unweighted instead (its errors
    then come from the residuals' scatter). None when not used."""
    if a is None or not np.any(m):
        return a
    unstated = ~np.isfinite(a[m])
    return None if np.mean(unstated) > MAX_UNSTATED_SHARE else a


class Unstated:
    """What a fit did with errors that sbdem did not state (NaN): points left out (an axis with
    a few unstated errors) and axes fitted unweighted (one with mostly unstated errors)."""

    def __init__(self, left_out=0, unused=()):
        self.left_out, self.unused = left_out, list(unused)

    def __bool__(self):
        return bool(self.left_out or self.unused)


def _unstated(x, y, sigma=None, sigma_x=None, positive_x=False):
    """How many points have finite x and y but an error that is not finite (sbdem states NaN
    where blocking cannot trust its error): they are left out of the fit, and counted; and which
    error arrays (y, x) are not used at all (see _stated_or_none)."""
    x = np.asarray(x, dtype=float).ravel()
    y = np.asarray(y, dtype=float).ravel()
    if x.shape != y.shape:
        return Unstated()
    m = np.isfinite(x) & np.isfinite(y) & ((x > 0) if positive_x else True)
    bad = np.zeros(x.shape, bool)
    unused = []
    for axis, a in (("y", sigma), ("x", sigma_x)):
        if a is not None:
            a = np.asarray(a, dtype=float).ravel()
            if a.shape == x.shape:
                if _stated_or_none(a, m) is None:
                    unused.append(axis)
                else:
                    bad |= ~np.isfinite(a)
    return Unstated(int((m & bad).sum()), unused)


def _clean_xy(x, y, sy, sx):
    """(kept for callers of the older interface) _clean with the errors of x."""
    return _clean(x, y, sy, sigma_x=sx)


def _wlinear(A, y, s):
    """Weighted linear least squares y ~ A c; returns (c, sse)."""
    w = 1.0 / s if s is not None else np.ones_like(y)
    c, *_ = np.linalg.lstsq(A * w[:, None], y * w, rcond=None)
    r = (A @ c - y) * w
    return c, float(r @ r)


# ---------------------------------------------------------------------------- the one fitter

def _slope(f, x, p):
    """df/dx of the model at the points (central differences), for the effective variance."""
    h = 1e-6 * np.maximum(np.abs(x), 1e-12)
    return (f(x + h, p) - f(x - h, p)) / (2 * h)


def _residuals(f, x, y, s, sx):
    def res(p):
        if sx is None:
            return (y - f(x, p)) / s
        eff = np.sqrt(s ** 2 + (_slope(f, x, p) * sx) ** 2)
        return (y - f(x, p)) / np.maximum(eff, 1e-300)
    return res


def _inside(p0, lo, hi):
    """A start strictly inside the bounds."""
    p = np.array(p0, dtype=float)
    for i in range(len(p)):
        a, b = lo[i], hi[i]
        if not math.isfinite(p[i]):
            p[i] = 0.5 * (a + b) if math.isfinite(a) and math.isfinite(b) else (a + 1 if math.isfinite(a) else
                                                                                  (b - 1 if math.isfinite(b) else 0))
        w = (b - a) if math.isfinite(a) and math.isfinite(b) else max(abs(p[i]), 1.0)
        eps = 1e-6 * w
        p[i] = min(max(p[i], a + eps), b - eps)
    return p


def _bounded_fit(law, formula, pars, f, x, y, s, sx, starts, error_bars=None, decades=None, unstated=None):
    """Fit y = f(x, p) over the parameters pars (fitted values, ln X for log ones), from each of
    starts, keep the least cost. Returns a FitResult in the reported parametrisation."""
    names = [q.name for q in pars]
    n, k = len(x), len(pars)
    weighted = s is not None or sx is not None
    sy = s if s is not None else (np.zeros_like(y) if sx is not None else np.ones_like(y))
    res = _residuals(f, x, y, sy, sx if weighted else None)
    lo = np.array([q.lo for q in pars], dtype=float)
    hi = np.array([q.hi for q in pars], dtype=float)
    best = None
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        for p0 in starts:
            try:
                # tight tolerances: the default 1e-8 on the cost leaves flat directions ~1e-4 off
                r = least_squares(res, _inside(p0, lo, hi), bounds=(lo, hi), method="trf", x_scale="jac",
                                  ftol=1e-13, xtol=1e-13, gtol=1e-13, max_nfev=4000 * k)
            except (ValueError, np.linalg.LinAlgError):
                continue
            if np.all(np.isfinite(r.fun)) and (best is None or r.cost < best.cost):
                best = r
    if best is None:
        return _failed(law, formula, names, n, "fit failed: no start converged to finite residuals")
    p, J = best.x, best.jac
    chi2 = float(np.sum(best.fun ** 2))
    dof = n - k
    chi2_red = chi2 / dof if dof > 0 else math.nan
    U, S, Vt = np.linalg.svd(J, full_matrices=False)
    norms = np.linalg.norm(J, axis=0)
    # singular: the columns of J, each scaled to unit length (so the parameters' units do not
    # matter), are dependent to within the finite differences' precision
    Sn = np.linalg.svd(J / np.where(norms > 0, norms, 1.0), compute_uv=False) if np.all(np.isfinite(J)) else S
    singular = not (S.size == k and np.all(norms > 0) and np.all(np.isfinite(S)) and Sn[-1] > SINGULAR_RCOND * Sn[0])
    if singular:
        cov = np.full((k, k), np.inf)
    else:
        cov = (Vt.T / S ** 2) @ Vt
    if not weighted:
        scaling = "unweighted: errors from the residuals' scatter"
        if dof > 0:
            cov = cov * chi2_red
    elif dof > 0 and chi2_red > 1:
        cov = cov * chi2_red
        scaling = (f"stated errors scaled by sqrt(chi2_red) = {math.sqrt(chi2_red):.3g} (the points scatter more "
                   f"than their error bars)")
    else:
        scaling = "stated errors (chi2_red <= 1: not scaled)"
    perr = np.sqrt(np.abs(np.diag(cov)))
    values, errors, constrained, reasons, at_bound = [], [], [], {}, []
    tol = 1e-7
    for i, q in enumerate(pars):
        on_lo = math.isfinite(q.lo) and p[i] - q.lo <= tol * max(1.0, abs(q.lo))
        on_hi = math.isfinite(q.hi) and q.hi - p[i] <= tol * max(1.0, abs(q.hi))
        if (on_lo and q.physical_lo) or (on_hi and q.physical_hi):
            p[i] = q.lo if on_lo else q.hi  # on a physical bound: the bound itself
        v = math.exp(p[i]) if q.log else float(p[i])
        e = v * perr[i] if q.log else float(perr[i])
        values.append(v)
        errors.append(e if math.isfinite(e) else math.inf)
        why = None
        if singular:
            why = "the covariance is singular (the data do not fix every parameter)"
        elif not math.isfinite(e):
            why = "its error is not finite"
        elif (on_lo and not q.physical_lo) or (on_hi and not q.physical_hi):
            lim = q.lo if on_lo else q.hi
            why = f"it ends on the fit's limit {math.exp(lim) if q.log else lim:.3g} (no physical bound)"
        elif q.span and decades is not None and decades < MIN_DECADES:
            why = f"x spans {decades:.2f} decades (a law in log x needs at least {MIN_DECADES:g})"
        elif q.kind == "positive" and e > abs(v):
            ratio = e / abs(v) if v != 0 else math.inf
            why = (f"relative error {ratio:.0%} > 100 %" if ratio < 10 else
                   f"error {ratio:.2g} times the value" if math.isfinite(ratio) else "value 0")
        elif q.kind == "offset" and e > max(abs(v), q.scale if math.isfinite(q.scale) else 0.0):
            why = f"error {e:.3g} larger than its value and than the data's largest magnitude {q.scale:.3g}"
        if (on_lo and q.physical_lo) or (on_hi and q.physical_hi):
            at_bound.append(q.name)
        constrained.append(why is None)
        if why:
            reasons[q.name] = why
    loose_shape = [q.name for q, c in zip(pars, constrained) if q.span and not c]
    if loose_shape:
        # the plateaus and limits of a law in log x are extrapolations along its shape: not
        # fixed when the shape is not
        for i, q in enumerate(pars):
            if q.kind == "offset" and constrained[i]:
                constrained[i] = False
                reasons[q.name] = f"the law's shape ({', '.join(loose_shape)}) is not fixed by the data"
    pf = p.copy()
    # unweighted, chi2 is the residuals' sum of squares in y's units: no chi2_red to state
    fr = FitResult(law, formula, names, values, errors, n, chi2_red if weighted else math.nan, True, "",
                   weighted,
                   model=lambda xx, pf=pf: f(np.asarray(xx, dtype=float), pf),
                   constrained=constrained, reasons=reasons, at_bound=at_bound,
                   error_bars=error_bars or ("the stated 1-sigma errors of the points" if weighted else "none"),
                   error_scaling=scaling,
                   method=("bounded least squares, effective variance (errors of x and y)" if sx is not None
                           else "bounded least squares (errors of y)" if s is not None
                           else "bounded least squares, unweighted"))
    if decades is not None:
        fr.extra["x_decades"] = decades
    if unstated and unstated.left_out:
        fr.extra["left_out_error_not_stated"] = unstated.left_out
    if unstated and unstated.unused:
        fr.extra["errors_not_used"] = (
            f"the errors of {' and '.join(unstated.unused)} are not stated (NaN) in more than "
            f"{MAX_UNSTATED_SHARE:.0%} of the points: that axis is fitted unweighted")
    if at_bound:
        fr.message = f"on a physical bound: {', '.join(at_bound)} (the unbounded optimum lies beyond it)"
    return fr


def _with_y_only(fr, refit):
    """Keep the fit with the errors of y alone beside one that used the errors of x too (when
    that fit constrains its parameters; else a note that it does not)."""
    if fr.ok and fr.method.startswith("bounded least squares, effective"):
        alt = refit()
        if alt.ok and alt.drawable:
            fr.extra["y_errors_only"] = {k: {"value": v, "error": e}
                                         for k, v, e in zip(alt.names, alt.values, alt.errors)}
        else:
            fr.extra["y_errors_only_note"] = ("the fit with the errors of y alone: " +
                                              (f"not done ({alt.message})" if not alt.ok else
                                               f"{', '.join(alt.weak())} not constrained"))
    return fr


# ---------------------------------------------------------------------------- linear laws

def fit_origin_line(p, tau, sigma=None, min_points=2, law="origin_line", formula="tau = mu_0global p",
                    names=("mu_0global",), sigma_x=None, error_bars=None):
    """tau = mu_0global p through the origin (mu_0global >= 0)."""
    x, y, s, sx = _clean(p, tau, sigma, sigma_x=sigma_x)
    un = _unstated(p, tau, sigma, sigma_x)
    n = len(x)
    if n < min_points:
        return _failed(law, formula, names, n, f"too few bins ({n} < {min_points})")
    if not np.any(x != 0):
        return _failed(law, formula, names, n, "all pressures are zero")
    c, _ = _wlinear(x[:, None], y, s)
    pars = [Par(names[0], "positive", lo=0.0)]
    return _bounded_fit(law, formula, pars, lambda xx, q: q[0] * xx, x, y, s, sx, [[max(c[0], 1e-6)]], error_bars,
                        unstated=un)


def _line_start(x, y, s):
    c, _ = _wlinear(np.column_stack([np.ones_like(x), x]), y, s)
    return c


def fit_packing(nu, p_star, sigma_p_star=None, sigma_nu=None, min_points=3, error_bars=None):
    """p* = a* (nu - nu_c), a* > 0, 0 < nu_c < 1. With the errors of both (the fields'
    p_star_stderr and nu_stderr) the effective variance weights each point by
    s_p*^2 + a*^2 s_nu^2 (orthogonal distance regression for a line); with those of nu only, by
    a* s_nu (nu is then the noisy one)."""
    law, formula = "packing", "p* = a* (nu - nu_c)"
    x, y, s, sx = _clean(nu, p_star, sigma_p_star, sigma_x=sigma_nu)
    un = _unstated(nu, p_star, sigma_p_star, sigma_nu)
    n = len(x)
    names = ["a*", "nu_c"]
    if n < min_points:
        return _failed(law, formula, names, n, f"too few bins ({n} < {min_points})")
    if np.ptp(x) == 0:
        return _failed(law, formula, names, n, "no spread in x")
    c0, c1 = _line_start(x, y, s)
    a0 = c1 if c1 > 0 else max(np.ptp(y) / np.ptp(x), 1e-6)
    nuc0 = -c0 / c1 if c1 > 0 else float(np.min(x))
    pars = [Par("a*", "positive", lo=0.0), Par("nu_c", "offset", scale=float(np.max(np.abs(x))), lo=0.0, hi=1.0)]
    f = lambda xx, q: q[0] * (xx - q[1])  # noqa: E731
    fr = _bounded_fit(law, formula, pars, f, x, y, s, sx, [[a0, nuc0]], error_bars, unstated=un)
    return _with_y_only(fr, lambda: _bounded_fit(law, formula, pars, f, x, y, s, None, [[a0, nuc0]]))


def fit_mu_fdev(fdev, mu, sigma=None, sigma_fdev=None, min_points=3, error_bars=None):
    """mu = mu_iso + b F_dev (mu_iso >= 0); with the errors of F_dev too: effective variance."""
    law, formula, names = "mu_fdev", "mu = mu_iso + b F_dev", ["mu_iso", "b"]
    x, y, s, sx = _clean(fdev, mu, sigma, sigma_x=sigma_fdev)
    un = _unstated(fdev, mu, sigma, sigma_fdev)
    n = len(x)
    if n < min_points:
        return _failed(law, formula, names, n, f"too few bins ({n} < {min_points})")
    if np.ptp(x) == 0:
        return _failed(law, formula, names, n, "no spread in x")
    c = _line_start(x, y, s)
    pars = [Par("mu_iso", "offset", scale=float(np.max(np.abs(y))), lo=0.0), Par("b", "positive")]
    f = lambda xx, q: q[0] + q[1] * xx  # noqa: E731
    fr = _bounded_fit(law, formula, pars, f, x, y, s, sx, [c], error_bars, unstated=un)
    return _with_y_only(fr, lambda: _bounded_fit(law, formula, pars, f, x, y, s, None, [c]))


# ---------------------------------------------------------------------------- power laws

def _fit_saturating_power(x, y, sigma, law, formula, names, min_points=5, sigma_x=None, error_bars=None,
                          offset_lo=0.0):
    """y = y_r - (x/x_0)^beta, x > 0; names = (y_r, x_0, beta); y_r >= offset_lo, beta in
    EXPONENT_LIMITS."""
    un = _unstated(x, y, sigma, sigma_x, positive_x=True)
    x, y, s, sx = _clean(x, y, sigma, positive_x=True, sigma_x=sigma_x)
    n = len(x)
    if n < min_points:
        return _failed(law, formula, names, n, f"too few points ({n} < {min_points})")
    if np.ptp(np.log(x)) < 1e-3:
        return _failed(law, formula, names, n, "no spread in x")
    # Starts: a profile over beta (for fixed beta the model is linear in y_r and c = x_0^-beta)
    cand = []
    for beta in np.geomspace(0.05, 5.0, 60):
        A = np.column_stack([np.ones_like(x), -(x ** beta)])
        c, sse = _wlinear(A, y, s)
        if c[1] > 0:
            cand.append((sse, beta, c))
    if not cand:
        return _failed(law, formula, names, n, "the data do not decrease with x (no positive power law)")
    cand.sort(key=lambda t: t[0])
    starts = [[c[0], -math.log(c[1]) / beta, beta] for _, beta, c in cand[:3]]

    def f(xx, q):
        return q[0] - np.exp(q[2] * (np.log(xx) - q[1]))

    pars = [Par(names[0], "offset", scale=float(np.max(np.abs(y))), lo=offset_lo),
            Par(names[1], "positive", log=True, span=True),
            Par(names[2], "positive", lo=EXPONENT_LIMITS[0], hi=EXPONENT_LIMITS[1], physical_lo=False,
                physical_hi=False, span=True)]
    decades = float(np.log10(x.max() / x.min()))
    fr = _bounded_fit(law, formula, pars, f, x, y, s, sx, starts, error_bars, decades, unstated=un)
    if fr.ok:
        fr.extra["x_range"] = [float(x.min()), float(x.max())]
    return fr


def fit_mu_kappa(kappa, mu0, sigma=None, min_points=4, error_bars=None):
    return _fit_saturating_power(kappa, mu0, sigma, "mu_kappa", "mu_0global(kappa) = mu_r - (kappa/kappa_0)^alpha",
                                 ["mu_r", "kappa_0", "alpha"], min_points, error_bars=error_bars)


def fit_mu_pstar(p_star, mu, sigma=None, min_points=5, sigma_p_star=None, error_bars=None):
    return _fit_saturating_power(p_star, mu, sigma, "mu_pstar", "mu(p*) = mu_r - (p*/p*_sigma)^beta1",
                                 ["mu_r", "p*_sigma", "beta1"], min_points, sigma_p_star, error_bars)


def fit_fdev_pstar(p_star, fdev, sigma=None, min_points=5, sigma_p_star=None, error_bars=None):
    return _fit_saturating_power(p_star, fdev, sigma, "fdev_pstar", "F_dev(p*) = F_r - (p*/p*_F)^beta2",
                                 ["F_r", "p*_F", "beta2"], min_points, sigma_p_star, error_bars)


# ---------------------------------------------------------------------------- rheology

def _fit_saturating(x, y, sigma, law, formula, names, min_points=5, sigma_x=None, error_bars=None):
    """y = y_0 + (y_2 - y_0)/(1 + x_0/x), x > 0; names = (y_0, y_2, x_0); y_0, y_2 >= 0 (a
    friction, a fabric norm); x_0 within SATURATION_REACH e-folds of the data's range."""
    un = _unstated(x, y, sigma, sigma_x, positive_x=True)
    x, y, s, sx = _clean(x, y, sigma, positive_x=True, sigma_x=sigma_x)
    n = len(x)
    if n < min_points:
        return _failed(law, formula, names, n, f"too few points ({n} < {min_points})")
    lx = np.log(x)
    if np.ptp(lx) < 1e-3:
        return _failed(law, formula, names, n, "no spread in x")
    # Starts: a profile over x_0 (for fixed x_0, y = y_0 (1 - t) + y_2 t, t = x/(x + x_0), is linear)
    cand = []
    for lx0 in np.linspace(lx.min() - 3, lx.max() + 3, 120):
        t = x / (x + math.exp(lx0))
        c, sse = _wlinear(np.column_stack([1 - t, t]), y, s)
        cand.append((sse, lx0, c))
    cand.sort(key=lambda t: t[0])
    starts = [[max(c[0], 0.0), max(c[1], 0.0), l0] for _, l0, c in cand[:3]]

    def f(xx, q):
        return q[0] + (q[1] - q[0]) / (1.0 + np.exp(q[2]) / xx)

    scale = float(np.max(np.abs(y)))
    pars = [Par(names[0], "offset", scale=scale, lo=0.0), Par(names[1], "offset", scale=scale, lo=0.0),
            Par(names[2], "positive", log=True, lo=lx.min() - SATURATION_REACH, hi=lx.max() + SATURATION_REACH,
                physical_lo=False, physical_hi=False, span=True)]
    decades = float(np.log10(x.max() / x.min()))
    fr = _bounded_fit(law, formula, pars, f, x, y, s, sx, starts, error_bars, decades, unstated=un)
    if fr.ok:
        fr.extra["x_range"] = [float(x.min()), float(x.max())]
    return fr


def fit_mu_I(I, mu, sigma=None, min_points=5, sigma_I=None, error_bars=None):
    return _fit_saturating(I, mu, sigma, "mu_I", "mu(I) = mu_0 + (mu_2 - mu_0)/(1 + I_0/I)",
                           ["mu_0", "mu_2", "I_0"], min_points, sigma_I, error_bars)


def fit_fdev_I(I, fdev, sigma=None, min_points=5, sigma_I=None, error_bars=None):
    return _fit_saturating(I, fdev, sigma, "fdev_I", "F_dev(I) = F_0 + (F_2 - F_0)/(1 + I_0F/I)",
                           ["F_0", "F_2", "I_0F"], min_points, sigma_I, error_bars)


def fit_mu_log(I, mu, mu_0, sigma=None, I_max=None, min_points=4, iterations=20, error_bars=None):
    """Below I*: mu = mu_0 [1 - alpha ln(I/I*)], mu_0 given (from the saturating fit), fitting
    alpha and I*. The bins used are those with I < I* (and I < I_max if given), found by
    iterating from I_max (default: all bins) until the selection no longer changes."""
    law, formula, names = "mu_log", "mu = mu_0 [1 - alpha ln(I/I*)] for I < I*", ["alpha", "I*"]
    x, y, s, _ = _clean(I, mu, sigma, positive_x=True)
    if not (mu_0 is not None and math.isfinite(mu_0) and mu_0 != 0):
        return _failed(law, formula, names, len(x), "no mu_0 (the saturating mu(I) fit failed or does not "
                                                    "constrain it)")
    cut = I_max if I_max is not None else np.inf
    sel = x < cut
    res = None

    def f(xx, q):
        return mu_0 * (1.0 - q[0] * (np.log(xx) - q[1]))

    for _ in range(iterations):
        n = int(sel.sum())
        if n < min_points:
            return _failed(law, formula, names, n, f"too few bins below I* ({n} < {min_points})")
        xs, ys = x[sel], y[sel]
        ss = s[sel] if s is not None else None
        if np.ptp(np.log(xs)) < 1e-3:
            return _failed(law, formula, names, n, "no spread in I")
        # linear start: mu = A + B ln I, alpha = -B/mu_0, ln I* = (A/mu_0 - 1)/alpha
        c, _ = _wlinear(np.column_stack([np.ones_like(xs), np.log(xs)]), ys, ss)
        alpha0 = -c[1] / mu_0
        if alpha0 == 0:
            return _failed(law, formula, names, n, "mu does not depend on ln I")
        lI0 = (c[0] / mu_0 - 1) / alpha0
        pars = [Par("alpha", "positive"), Par("I*", "positive", log=True, lo=-700.0, hi=700.0,
                                              physical_lo=False, physical_hi=False)]
        res = _bounded_fit(law, formula, pars, f, xs, ys, ss, None, [[alpha0, lI0]], error_bars,
                           float(np.log10(xs.max() / xs.min())))
        if not res.ok:
            return res
        res.extra.update({"mu_0_fixed": mu_0, "I_range": [float(xs.min()), float(xs.max())]})
        Is = res.values[1]
        new = x < min(cut, Is)
        if np.array_equal(new, sel):
            break
        sel = new
    else:
        res.message = "the selection I < I* did not settle; last iteration reported"
    if res is not None and not math.isfinite(res.values[1]):
        return _failed(law, formula, names, res.n, "I* is not finite")
    return res
