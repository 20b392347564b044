"""The laws of SPEC section 6, fitted with parameter uncertainties.

Every fit is a weighted least-squares fit (scipy.optimize.curve_fit) of y(x) with the 1-sigma
errors `sigma` of y (the NAME_stderr fields of fields.h5 where there are any; errors of x are
not propagated). Reported errors are 1 sigma: the covariance with absolute sigma, scaled up
by the reduced chi-square when that exceeds 1 (the scatter between bins is then larger than
their statistical errors: the Birge ratio). Without sigma the fit is unweighted and the
covariance is scaled by the residuals. Scale parameters (kappa_0, p*_sigma, p*_F, I_0, I*)
are fitted as logarithms (they are positive and span decades) and reported with
err(X) = X err(ln X).

Each fit returns a FitResult; one that cannot be done (too few points, no convergence,
non-finite covariance) has ok = False and a message, and never raises.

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
from scipy.optimize import OptimizeWarning, curve_fit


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
    extra: dict = field(default_factory=dict)  # fixed parameters, ranges
    model: object = None          # callable y(x) with the fitted parameters, when ok

    def value(self, name):
        return self.values[self.names.index(name)] if self.ok else math.nan

    def error(self, name):
        return self.errors[self.names.index(name)] if self.ok else math.nan

    def weak(self):
        """Parameters whose 1-sigma error exceeds their magnitude (not constrained by the data)."""
        return [k for k, v, e in zip(self.names, self.values, self.errors) if self.ok and e > abs(v)]

    def as_dict(self):
        d = {"law": self.law, "formula": self.formula, "ok": self.ok, "n": self.n, "message": self.message,
             "chi2_red": self.chi2_red, "weighted": self.weighted}
        if self.ok:
            d["parameters"] = {k: {"value": v, "error": e} for k, v, e in zip(self.names, self.values, self.errors)}
            d["weakly_constrained"] = self.weak()
        d.update(self.extra)
        return d


def _failed(law, formula, names, n, msg):
    return FitResult(law, formula, list(names), n=n, ok=False, message=msg)


def _clean(x, y, sigma, positive_x=False):
    x = np.asarray(x, dtype=float).ravel()
    y = np.asarray(y, dtype=float).ravel()
    s = None if sigma is None else np.asarray(sigma, dtype=float).ravel()
    m = np.isfinite(x) & np.isfinite(y)
    if positive_x:
        m &= x > 0
    if s is not None:
        m &= np.isfinite(s)
    x, y = x[m], y[m]
    if s is not None:
        s = s[m]
        good = s > 0
        if not np.any(good):
            s = None
        else:
            # a zero stderr (one block, or a constant field) is not infinitely precise: give it
            # the smallest positive error of the set
            s = np.where(good, s, np.min(s[good]))
    return x, y, s


def _curve_fit(f, x, y, s, p0, bounds=(-np.inf, np.inf)):
    """curve_fit -> (popt, perr, chi2_red, weighted); raises RuntimeError/ValueError on failure."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", OptimizeWarning)
        warnings.simplefilter("ignore", RuntimeWarning)
        popt, pcov = curve_fit(f, x, y, p0=p0, sigma=s, absolute_sigma=s is not None, bounds=bounds,
                               maxfev=20000)
    dof = len(x) - len(popt)
    res = (y - f(x, *popt)) / (s if s is not None else 1.0)
    chi2 = float(np.sum(res ** 2))
    chi2_red = chi2 / dof if dof > 0 else math.nan
    if s is not None and dof > 0 and chi2_red > 1:
        pcov = pcov * chi2_red
    perr = np.sqrt(np.diag(pcov))
    if not np.all(np.isfinite(perr)) or not np.all(np.isfinite(popt)):
        raise RuntimeError("the covariance is not finite (parameters not determined by the data)")
    return popt, perr, chi2_red, s is not None


def _wlinear(A, y, s):
    """Weighted linear least squares y ~ A c; returns (c, sse)."""
    w = 1.0 / s if s is not None else np.ones_like(y)
    c, *_ = np.linalg.lstsq(A * w[:, None], y * w, rcond=None)
    r = (A @ c - y) * w
    return c, float(r @ r)


# ---------------------------------------------------------------------------- linear laws

def fit_origin_line(p, tau, sigma=None, min_points=2, law="origin_line",
                    formula="tau = mu_0global p", names=("mu_0global",)):
    x, y, s = _clean(p, tau, sigma)
    n = len(x)
    if n < min_points:
        return _failed(law, formula, names, n, f"too few bins ({n} < {min_points})")
    if not np.any(x != 0):
        return _failed(law, formula, names, n, "all pressures are zero")
    f = lambda x, m: m * x  # noqa: E731
    try:
        c, _ = _wlinear(x[:, None], y, s)
        popt, perr, chi2, wtd = _curve_fit(f, x, y, s, [c[0]])
    except (RuntimeError, ValueError, np.linalg.LinAlgError) as e:
        return _failed(law, formula, names, n, f"fit failed: {e}")
    m = popt[0]
    return FitResult(law, formula, list(names), [m], [perr[0]], n, chi2, True, "", wtd,
                     model=lambda x: m * np.asarray(x))


def _fit_line(x, y, s, law, formula, names, min_points, to_params, model_of, sx=None):
    """y = c0 + c1 x, reported through to_params(c0, c1, cov) -> (values, errors). With errors sx
    of x as well as s of y: orthogonal distance regression (scipy.odr), which minimises
    sum (y - c0 - c1 x)^2 / (s^2 + c1^2 sx^2) and so is not biased by the noise of x."""
    n = len(x)
    if n < min_points:
        return _failed(law, formula, names, n, f"too few bins ({n} < {min_points})")
    if np.ptp(x) == 0:
        return _failed(law, formula, names, n, "no spread in x")
    f = lambda x, c0, c1: c0 + c1 * x  # noqa: E731
    try:
        c, _ = _wlinear(np.column_stack([np.ones_like(x), x]), y, s)
        dof = n - 2
        if sx is not None and s is not None:
            from scipy import odr
            c_ols, _ = _wlinear(np.column_stack([np.ones_like(x), x]), y, None)
            out = odr.ODR(odr.RealData(x, y, sx=sx, sy=s), odr.Model(lambda B, xx: B[0] + B[1] * xx),
                          beta0=c_ols, maxit=5000).run()
            if out.info % 10 not in (1, 2, 3):  # 1-3: converged (ODRPACK's info)
                raise RuntimeError("orthogonal distance regression: " + "; ".join(out.stopreason))
            popt, pcov = out.beta, out.cov_beta
            chi2 = float(out.res_var) if dof > 0 else math.nan
        else:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", OptimizeWarning)
                popt, pcov = curve_fit(f, x, y, p0=c, sigma=s, absolute_sigma=s is not None)
            res = (y - f(x, *popt)) / (s if s is not None else 1.0)
            chi2 = float(np.sum(res ** 2)) / dof if dof > 0 else math.nan
        if s is not None and dof > 0 and chi2 > 1:
            pcov = pcov * chi2
        if not np.all(np.isfinite(pcov)):
            raise RuntimeError("the covariance is not finite")
        vals, errs = to_params(popt[0], popt[1], pcov)
    except (RuntimeError, ValueError, ZeroDivisionError, np.linalg.LinAlgError) as e:
        return _failed(law, formula, names, n, f"fit failed: {e}")
    if not (np.all(np.isfinite(vals)) and np.all(np.isfinite(errs))):
        return _failed(law, formula, names, n, "parameters not finite (degenerate data)")
    fr = FitResult(law, formula, list(names), list(vals), list(errs), n, chi2, True, "", s is not None,
                   model=model_of(*vals))
    if sx is not None and s is not None:
        fr.extra["method"] = "orthogonal distance regression (errors of x and y)"
    return fr


def _clean_xy(x, y, sy, sx):
    """_clean with the errors of x as well; sx becomes None when absent or nowhere positive
    (zero errors are raised to the smallest positive one, like those of y)."""
    x = np.asarray(x, dtype=float).ravel()
    y = np.asarray(y, dtype=float).ravel()
    sxa = None if sx is None else np.asarray(sx, dtype=float).ravel()
    if sxa is not None and sxa.shape != x.shape:
        sxa = None
    if sxa is not None:
        keep = np.isfinite(sxa)
        x, y, sxa = x[keep], y[keep], sxa[keep]
        sy = None if sy is None else np.asarray(sy, dtype=float).ravel()[keep]
    m = np.isfinite(x) & np.isfinite(y)
    if sy is not None:
        m &= np.isfinite(np.asarray(sy, dtype=float).ravel())
    xx, yy, ss = _clean(x[m], y[m], None if sy is None else np.asarray(sy, dtype=float).ravel()[m])
    if sxa is not None:
        sxa = sxa[m]
        sxa = np.where(sxa > 0, sxa, np.min(sxa[sxa > 0])) if np.any(sxa > 0) else None
    return xx, yy, ss, sxa


def fit_packing(nu, p_star, sigma_p_star=None, sigma_nu=None, min_points=3):
    """p* = a* (nu - nu_c). With the errors of both (the fields' p_star_stderr and nu_stderr):
    orthogonal distance regression; with those of p* only (or none): p* on nu; with those of
    nu only: nu = nu_c + p*/a* (nu is then the noisy one)."""
    formula, names = "p* = a* (nu - nu_c)", ["a*", "nu_c"]
    model_of = lambda a, nuc: (lambda v: a * (np.asarray(v) - nuc))  # noqa: E731
    if sigma_nu is not None and sigma_p_star is None:
        x, y, s, sx = _clean_xy(p_star, nu, sigma_nu, None)

        def inverse(c0, c1, cov):
            return [1.0 / c1, c0], [math.sqrt(cov[1, 1]) / c1 ** 2, math.sqrt(cov[0, 0])]

        return _fit_line(x, y, s, "packing", formula, names, min_points, inverse, model_of)
    x, y, s, sx = _clean_xy(nu, p_star, sigma_p_star, sigma_nu)

    def direct(c0, c1, cov):
        # p* = c0 + c1 nu: a* = c1, nu_c = -c0/c1; gradient of nu_c wrt (c0, c1): (-1/c1, c0/c1^2)
        g = np.array([-1.0 / c1, c0 / c1 ** 2])
        return [c1, -c0 / c1], [math.sqrt(cov[1, 1]), math.sqrt(max(0.0, g @ cov @ g))]

    return _fit_line(x, y, s, "packing", formula, names, min_points, direct, model_of, sx=sx)


def fit_mu_fdev(fdev, mu, sigma=None, sigma_fdev=None, min_points=3):
    """mu = mu_iso + b F_dev (with the errors of F_dev too: orthogonal distance regression)."""
    x, y, s, sx = _clean_xy(fdev, mu, sigma, sigma_fdev)

    def to_params(c0, c1, cov):
        return [c0, c1], [math.sqrt(cov[0, 0]), math.sqrt(cov[1, 1])]

    return _fit_line(x, y, s, "mu_fdev", "mu = mu_iso + b F_dev", ["mu_iso", "b"], min_points, to_params,
                     lambda a, b: (lambda f: a + b * np.asarray(f)), sx=sx)


# ---------------------------------------------------------------------------- power laws

def _fit_saturating_power(x, y, sigma, law, formula, names, min_points=5):
    """y = y_r - (x/x_0)^beta, x > 0; names = (y_r, x_0, beta)."""
    x, y, s = _clean(x, y, sigma, positive_x=True)
    n = len(x)
    if n < min_points:
        return _failed(law, formula, names, n, f"too few points ({n} < {min_points})")
    if np.ptp(np.log(x)) < 1e-3:
        return _failed(law, formula, names, n, "no spread in x")
    # Profile over beta: for fixed beta the model is linear in (y_r, c = x_0^-beta).
    best = None
    for beta in np.geomspace(0.05, 5.0, 60):  # inside the fit's bounds [0.02, 20]
        A = np.column_stack([np.ones_like(x), -(x ** beta)])
        c, sse = _wlinear(A, y, s)
        if c[1] > 0 and (best is None or sse < best[0]):
            best = (sse, beta, c)
    if best is None:
        return _failed(law, formula, names, n, "the data do not decrease with x (no positive power law)")
    _, beta0, c = best
    lnx0 = -math.log(c[1]) / beta0

    def f(x, yr, lnx0, beta):
        return yr - np.exp(beta * (np.log(x) - lnx0))

    try:
        popt, perr, chi2, wtd = _curve_fit(f, x, y, s, [c[0], lnx0, beta0],
                                           bounds=([-np.inf, -np.inf, 0.02], [np.inf, np.inf, 20.0]))
    except (RuntimeError, ValueError, np.linalg.LinAlgError) as e:
        return _failed(law, formula, names, n, f"fit failed: {e}")
    yr, lx, beta = popt
    x0 = math.exp(lx)
    vals = [yr, x0, beta]
    errs = [perr[0], x0 * perr[1], perr[2]]
    return FitResult(law, formula, list(names), vals, errs, n, chi2, True, "", wtd,
                     extra={"x_range": [float(x.min()), float(x.max())]},
                     model=lambda xx: f(np.asarray(xx, dtype=float), yr, lx, beta))


def fit_mu_kappa(kappa, mu0, sigma=None, min_points=4):
    return _fit_saturating_power(kappa, mu0, sigma, "mu_kappa", "mu_0global(kappa) = mu_r - (kappa/kappa_0)^alpha",
                                 ["mu_r", "kappa_0", "alpha"], min_points)


def fit_mu_pstar(p_star, mu, sigma=None, min_points=5):
    return _fit_saturating_power(p_star, mu, sigma, "mu_pstar", "mu(p*) = mu_r - (p*/p*_sigma)^beta1",
                                 ["mu_r", "p*_sigma", "beta1"], min_points)


def fit_fdev_pstar(p_star, fdev, sigma=None, min_points=5):
    return _fit_saturating_power(p_star, fdev, sigma, "fdev_pstar", "F_dev(p*) = F_r - (p*/p*_F)^beta2",
                                 ["F_r", "p*_F", "beta2"], min_points)


# ---------------------------------------------------------------------------- rheology

def _fit_saturating(x, y, sigma, law, formula, names, min_points=5):
    """y = y_0 + (y_2 - y_0)/(1 + x_0/x), x > 0; names = (y_0, y_2, x_0)."""
    x, y, s = _clean(x, y, sigma, positive_x=True)
    n = len(x)
    if n < min_points:
        return _failed(law, formula, names, n, f"too few points ({n} < {min_points})")
    lx = np.log(x)
    if np.ptp(lx) < 1e-3:
        return _failed(law, formula, names, n, "no spread in x")
    # Profile over x_0: for fixed x_0 the model y = y_0 (1 - t) + y_2 t, t = x/(x + x_0), is linear.
    best = None
    for lx0 in np.linspace(lx.min() - 3, lx.max() + 3, 120):
        t = x / (x + math.exp(lx0))
        c, sse = _wlinear(np.column_stack([1 - t, t]), y, s)
        if best is None or sse < best[0]:
            best = (sse, lx0, c)
    _, lx00, c = best

    def f(x, y0, y2, lx0):
        return y0 + (y2 - y0) / (1.0 + np.exp(lx0) / x)

    try:
        # x_0 kept within a few decades of the data: beyond, the law is a straight line in it
        popt, perr, chi2, wtd = _curve_fit(f, x, y, s, [c[0], c[1], lx00],
                                           bounds=([-np.inf, -np.inf, lx.min() - 7], [np.inf, np.inf, lx.max() + 7]))
    except (RuntimeError, ValueError, np.linalg.LinAlgError) as e:
        return _failed(law, formula, names, n, f"fit failed: {e}")
    y0, y2, l0 = popt
    x0 = math.exp(l0)
    return FitResult(law, formula, list(names), [y0, y2, x0], [perr[0], perr[1], x0 * perr[2]], n, chi2, True,
                     "", wtd, extra={"x_range": [float(x.min()), float(x.max())]},
                     model=lambda xx: f(np.asarray(xx, dtype=float), y0, y2, l0))


def fit_mu_I(I, mu, sigma=None, min_points=5):
    return _fit_saturating(I, mu, sigma, "mu_I", "mu(I) = mu_0 + (mu_2 - mu_0)/(1 + I_0/I)",
                           ["mu_0", "mu_2", "I_0"], min_points)


def fit_fdev_I(I, fdev, sigma=None, min_points=5):
    return _fit_saturating(I, fdev, sigma, "fdev_I", "F_dev(I) = F_0 + (F_2 - F_0)/(1 + I_0F/I)",
                           ["F_0", "F_2", "I_0F"], min_points)


def fit_mu_log(I, mu, mu_0, sigma=None, I_max=None, min_points=4, iterations=20):
    """Below I*: mu = mu_0 [1 - alpha ln(I/I*)], mu_0 given (from the saturating fit), fitting
    alpha and I*. The bins used are those with I < I* (and I < I_max if given), found by
    iterating from I_max (default: all bins) until the selection no longer changes."""
    law, formula, names = "mu_log", "mu = mu_0 [1 - alpha ln(I/I*)] for I < I*", ["alpha", "I*"]
    x, y, s = _clean(I, mu, sigma, positive_x=True)
    if not (mu_0 is not None and math.isfinite(mu_0) and mu_0 != 0):
        return _failed(law, formula, names, len(x), "no mu_0 (the saturating mu(I) fit failed)")
    cut = I_max if I_max is not None else np.inf
    sel = x < cut
    res = None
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

        def f(x, alpha, lIs):
            return mu_0 * (1.0 - alpha * (np.log(x) - lIs))

        try:
            popt, perr, chi2, wtd = _curve_fit(f, xs, ys, ss, [alpha0, lI0])
        except (RuntimeError, ValueError, np.linalg.LinAlgError) as e:
            return _failed(law, formula, names, n, f"fit failed: {e}")
        alpha, lIs = popt
        Is = math.exp(lIs) if lIs < 700 else math.inf
        res = FitResult(law, formula, list(names), [alpha, Is], [perr[0], Is * perr[1]], n, chi2, True, "", wtd,
                        extra={"mu_0_fixed": mu_0, "I_range": [float(xs.min()), float(xs.max())]},
                        model=lambda xx, a=alpha, l=lIs: f(np.asarray(xx, dtype=float), a, l))
        new = (x < min(cut, Is))
        if np.array_equal(new, sel):
            break
        sel = new
    else:
        res.message = "the selection I < I* did not settle; last iteration reported"
    if res is not None and not math.isfinite(res.values[1]):
        return _failed(law, formula, names, res.n, "I* is not finite")
    return res
