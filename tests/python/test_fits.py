#!/usr/bin/python3
"""The fitters of tools/sbdem_tools/fits.py recover known parameters.

For every law of SPEC section 6: synthetic data from known parameters with Gaussian noise of
known sigma -> the fit recovers each parameter within 3 of its stated 1-sigma errors, with a
reduced chi-square near 1. Then a coverage check of the stated errors: over many noise
realisations about 68 % of the fits land within 1 sigma of the truth. The honesty rules of
issue 27 (class Honesty): parameters the data do not fix are flagged and their law is not
drawn (a power law over less than a decade, a relative error above 100 %, a singular
covariance, a saturation beyond the data), the physical bounds hold (F_2, mu_iso >= 0), and on
data with noisy x the fit with the errors of x and y beats the fit with those of y alone. And
the robustness contract: fits that cannot be done report so and never raise.

Run: /usr/bin/python3 tests/python/test_fits.py   (or through tests/scripts/rheology_fits.sh)
"""
import math
import sys
import unittest
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "tools"))
from sbdem_tools import fits  # noqa: E402

RNG_SEED = 20240607


def noisy(rng, y, sigma):
    return y + rng.normal(0.0, 1.0, size=np.shape(y)) * sigma


# Each case: (name, fitter(x, y, sigma), truth {param: value}, x, y_true(x), sigma of y)
def cases():
    cs = []
    p = np.linspace(20, 400, 60)
    cs.append(("origin_line", lambda x, y, s: fits.fit_origin_line(x, y, s), {"mu_0global": 0.31},
               p, lambda x: 0.31 * x, 2.0 + 0.01 * p))
    kappa = np.geomspace(1e-5, 5e-3, 14)
    cs.append(("mu_kappa", lambda x, y, s: fits.fit_mu_kappa(x, y, s),
               {"mu_r": 0.33, "kappa_0": 0.04, "alpha": 0.5},
               kappa, lambda k: 0.33 - (k / 0.04) ** 0.5, np.full(kappa.shape, 0.004)))
    pst = np.geomspace(1e-4, 3e-2, 120)
    cs.append(("mu_pstar", lambda x, y, s: fits.fit_mu_pstar(x, y, s),
               {"mu_r": 0.32, "p*_sigma": 0.12, "beta1": 0.5},
               pst, lambda q: 0.32 - (q / 0.12) ** 0.5, np.full(pst.shape, 0.01)))
    nu = np.linspace(0.58, 0.66, 80)
    cs.append(("packing", lambda x, y, s: fits.fit_packing(x, y, s), {"a*": 0.33, "nu_c": 0.585},
               nu, lambda v: 0.33 * (v - 0.585), np.full(nu.shape, 5e-4)))
    cs.append(("fdev_pstar", lambda x, y, s: fits.fit_fdev_pstar(x, y, s),
               {"F_r": 0.12, "p*_F": 0.9, "beta2": 0.45},
               pst, lambda q: 0.12 - (q / 0.9) ** 0.45, np.full(pst.shape, 0.003)))
    fd = np.linspace(0.02, 0.12, 80)
    cs.append(("mu_fdev", lambda x, y, s: fits.fit_mu_fdev(x, y, s), {"mu_iso": 0.05, "b": 2.2},
               fd, lambda f: 0.05 + 2.2 * f, np.full(fd.shape, 0.01)))
    I = np.geomspace(1e-3, 2.0, 120)
    cs.append(("mu_I", lambda x, y, s: fits.fit_mu_I(x, y, s), {"mu_0": 0.16, "mu_2": 0.48, "I_0": 0.3},
               I, lambda i: 0.16 + (0.48 - 0.16) / (1 + 0.3 / i), np.full(I.shape, 0.01)))
    cs.append(("fdev_I", lambda x, y, s: fits.fit_fdev_I(x, y, s), {"F_0": 0.10, "F_2": 0.03, "I_0F": 0.2},
               I, lambda i: 0.10 + (0.03 - 0.10) / (1 + 0.2 / i), np.full(I.shape, 0.004)))
    Il = np.geomspace(1e-5, 1e-2, 80)
    cs.append(("mu_log", lambda x, y, s: fits.fit_mu_log(x, y, 0.16, s, I_max=2e-2), {"alpha": 0.02, "I*": 0.03},
               Il, lambda i: 0.16 * (1 - 0.02 * np.log(i / 0.03)), np.full(Il.shape, 0.002)))
    return cs


class RecoverParameters(unittest.TestCase):
    def test_every_law_within_3_sigma(self):
        rng = np.random.default_rng(RNG_SEED)
        for name, fitter, truth, x, yfun, sigma in cases():
            with self.subTest(law=name):
                y = noisy(rng, yfun(x), sigma)
                r = fitter(x, y, sigma)
                self.assertTrue(r.ok, f"{name}: {r.message}")
                self.assertEqual(r.n, len(x))
                self.assertTrue(r.weighted)
                for k, v in truth.items():
                    val, err = r.value(k), r.error(k)
                    self.assertTrue(math.isfinite(err) and err > 0, f"{name}.{k}: error {err}")
                    self.assertLess(abs(val - v), 3 * err, f"{name}.{k}: fitted {val} +- {err}, truth {v}")
                    # the error is a real constraint, not a huge number that makes anything pass
                    self.assertLess(err, 0.5 * abs(v), f"{name}.{k}: error {err} is not informative")
                self.assertLess(abs(r.chi2_red - 1), 0.6, f"{name}: chi2_red {r.chi2_red}")
                # the model curve is the fitted law
                self.assertTrue(np.all(np.isfinite(r.model(x))))

    def test_stated_errors_cover_68_percent(self):
        rng = np.random.default_rng(RNG_SEED + 1)
        reps = 120
        for name, fitter, truth, x, yfun, sigma in cases():
            with self.subTest(law=name):
                inside = total = 0
                for _ in range(reps):
                    r = fitter(x, noisy(rng, yfun(x), sigma), sigma)
                    self.assertTrue(r.ok, f"{name}: {r.message}")
                    for k, v in truth.items():
                        inside += abs(r.value(k) - v) < r.error(k)
                        total += 1
                frac = inside / total
                self.assertGreater(frac, 0.55, f"{name}: only {frac:.2f} within 1 sigma")
                self.assertLess(frac, 0.85, f"{name}: {frac:.2f} within 1 sigma: errors too large")

    def test_errors_in_x(self):
        """Packing and mu(F_dev) with noisy x as well (the fields' nu and F_dev have stderr too):
        orthogonal distance regression recovers the parameters where a plain fit of y on x
        would be biased (regression dilution), and its errors cover the truth."""
        rng = np.random.default_rng(RNG_SEED + 4)
        nu_true = np.linspace(0.586, 0.600, 100)
        a, nuc = 0.33, 0.585
        ps_true = a * (nu_true - nuc)
        s_nu, s_ps = np.full(100, 1.5e-3), np.full(100, 1e-4)
        fd_true = np.linspace(0.02, 0.12, 100)
        s_fd, s_mu = np.full(100, 0.012), np.full(100, 0.01)
        hits = tot = 0
        for rep in range(60):
            nu = noisy(rng, nu_true, s_nu)
            ps = noisy(rng, ps_true, s_ps)
            r = fits.fit_packing(nu, ps, s_ps, s_nu)
            self.assertTrue(r.ok, r.message)
            fd = noisy(rng, fd_true, s_fd)
            mu = noisy(rng, 0.05 + 2.2 * fd_true, s_mu)
            q = fits.fit_mu_fdev(fd, mu, s_mu, s_fd)
            self.assertTrue(q.ok, q.message)
            for res, truth in ((r, {"a*": a, "nu_c": nuc}), (q, {"mu_iso": 0.05, "b": 2.2})):
                for k, v in truth.items():
                    if rep == 0:
                        self.assertLess(abs(res.value(k) - v), 3 * res.error(k), f"{res.law}.{k}")
                    hits += abs(res.value(k) - v) < res.error(k)
                    tot += 1
        self.assertGreater(hits / tot, 0.55)
        self.assertLess(hits / tot, 0.85)
        # noise in nu only: nu = nu_c + p*/a*
        nu = noisy(rng, nu_true, s_nu)
        r = fits.fit_packing(nu, ps_true, None, s_nu)
        self.assertTrue(r.ok)
        self.assertLess(abs(r.value("a*") - a), 3 * r.error("a*"))
        self.assertLess(abs(r.value("nu_c") - nuc), 3 * r.error("nu_c"))

    def test_unweighted_fit_scales_errors_by_residuals(self):
        rng = np.random.default_rng(RNG_SEED + 2)
        x = np.linspace(0.58, 0.66, 200)
        y = noisy(rng, 0.33 * (x - 0.585), 5e-4)
        r = fits.fit_packing(x, y, None)
        self.assertTrue(r.ok)
        self.assertFalse(r.weighted)
        w = fits.fit_packing(x, y, np.full(x.shape, 5e-4))
        for k in ("a*", "nu_c"):
            self.assertAlmostEqual(r.error(k) / w.error(k), 1.0, delta=0.2)

    def test_underestimated_sigma_inflates_errors(self):
        # scatter 5x the stated sigma: the errors grow with the Birge ratio (about 5)
        rng = np.random.default_rng(RNG_SEED + 3)
        p = np.linspace(20, 400, 100)
        s = np.full(p.shape, 2.0)
        y = noisy(rng, 0.3 * p, 5 * s)
        r = fits.fit_origin_line(p, y, s)
        honest = fits.fit_origin_line(p, y, 5 * s)
        self.assertAlmostEqual(r.error("mu_0global") / honest.error("mu_0global"), 1.0, delta=0.25)

    def test_zero_and_missing_sigma_are_handled(self):
        x = np.geomspace(1e-4, 1e-2, 30)
        y = 0.32 - (x / 0.12) ** 0.5
        s = np.full(x.shape, 0.01)
        s[:5] = 0.0
        s[5] = np.nan  # that point is dropped
        r = fits.fit_mu_pstar(x, y + 1e-3 * np.sin(np.arange(30)), s)
        self.assertTrue(r.ok, r.message)
        self.assertEqual(r.n, 29)


class Honesty(unittest.TestCase):
    """Issue 27 item 3: parameters the data do not fix are flagged (and their laws not drawn),
    physical bounds hold, the errors of x are used, and each fit says what its errors are."""

    def test_constrained_fit_is_drawn_and_says_its_errors(self):
        rng = np.random.default_rng(RNG_SEED + 10)
        pst = np.geomspace(1e-4, 3e-2, 120)
        s = np.full(pst.shape, 0.01)
        r = fits.fit_mu_pstar(pst, noisy(rng, 0.32 - (pst / 0.12) ** 0.5, 3 * s), s,
                              error_bars="time error of one run")
        self.assertTrue(r.drawable, r.reasons)
        self.assertEqual(r.weak(), [])
        self.assertEqual(r.error_bars, "time error of one run")
        self.assertIn("scaled by sqrt(chi2_red)", r.error_scaling)  # scatter 3x the stated errors
        d = r.as_dict()
        for k in ("chi2_red", "n", "error_bars", "error_scaling", "method", "drawn"):
            self.assertIn(k, d)
        self.assertTrue(all(p["constrained"] for p in d["parameters"].values()))
        honest = fits.fit_mu_pstar(pst, noisy(rng, 0.32 - (pst / 0.12) ** 0.5, s), s)
        self.assertIn("not scaled", honest.error_scaling)

    def test_power_law_over_less_than_a_decade_is_not_constrained(self):
        """The paper reference row: p* over 0.8 decades; the free fit gave beta1 = 7.2 +- 50 and
        drew it. Exponent and scale are flagged, the plateau with them, and it is not drawn."""
        rng = np.random.default_rng(RNG_SEED + 11)
        pst = np.geomspace(1.4e-3, 8.7e-3, 15)
        s = np.full(pst.shape, 0.004)
        r = fits.fit_mu_pstar(pst, noisy(rng, 0.32 - (pst / 0.12) ** 0.5, s), s)
        self.assertTrue(r.ok, r.message)
        self.assertFalse(r.drawable)
        self.assertEqual(set(r.weak()), {"mu_r", "p*_sigma", "beta1"})
        self.assertIn("decades", r.reasons["beta1"])
        self.assertIn("shape", r.reasons["mu_r"])
        self.assertFalse(r.as_dict()["drawn"])

    def test_large_relative_error_is_not_constrained(self):
        rng = np.random.default_rng(RNG_SEED + 12)
        k = np.geomspace(1e-5, 3e-3, 12)
        s = np.full(k.shape, 0.01)  # noise far above the variation of the law
        r = fits.fit_mu_kappa(k, noisy(rng, 0.17 - (k / 0.5) ** 0.5, s), s)
        self.assertTrue(r.ok, r.message)
        self.assertFalse(r.drawable)
        self.assertTrue(any("relative error" in w or "limit" in w for w in r.reasons.values()), r.reasons)

    def test_singular_covariance_is_not_constrained(self):
        """Two parameters the model cannot tell apart: the covariance is singular."""
        x = np.linspace(1.0, 2.0, 20)
        y = 0.3 * x
        pars = [fits.Par("a"), fits.Par("b")]
        r = fits._bounded_fit("t", "y = (a + b) x", pars, lambda xx, q: (q[0] + q[1]) * xx, x, y,
                              np.full(x.shape, 0.01), None, [[0.1, 0.1]])
        self.assertTrue(r.ok)
        self.assertEqual(r.weak(), ["a", "b"])
        self.assertIn("singular", r.reasons["a"])
        self.assertFalse(r.drawable)

    def test_saturation_beyond_the_data_is_not_constrained(self):
        """mu(I) on data that never bend (I far below I_0): I_0 runs to the fit's limit, which
        is no physical bound."""
        I = np.geomspace(1e-5, 1e-3, 40)
        mu = 0.15 + 30.0 * I
        r = fits.fit_mu_I(I, mu + 1e-4 * np.sin(np.arange(40)), np.full(I.shape, 1e-3))
        self.assertTrue(r.ok, r.message)
        self.assertFalse(r.drawable)
        self.assertIn("I_0", r.weak())

    def test_physical_bounds_hold(self):
        rng = np.random.default_rng(RNG_SEED + 13)
        I = np.geomspace(1e-3, 1.0, 80)
        s = np.full(I.shape, 0.004)
        # the laptop's fast rows: F_dev falls towards zero at large I; a free fit gave F_2 = -0.03
        fd = noisy(rng, 0.11 + (-0.03 - 0.11) / (1 + 0.2 / I), s)
        r = fits.fit_fdev_I(I, fd, s)
        self.assertTrue(r.ok, r.message)
        self.assertGreaterEqual(r.value("F_2"), 0.0)
        self.assertGreaterEqual(r.value("F_0"), 0.0)
        self.assertIn("F_2", r.at_bound)
        self.assertEqual(r.value("F_2"), 0.0)
        # an intercept the data put below zero: mu_iso = 0 on its bound, b still fitted
        fdev = np.linspace(0.05, 0.12, 60)
        m = fits.fit_mu_fdev(fdev, noisy(rng, -0.03 + 2.0 * fdev, 0.002), np.full(60, 0.002))
        self.assertEqual(m.value("mu_iso"), 0.0)
        self.assertIn("mu_iso", m.at_bound)
        self.assertGreater(m.value("b"), 0)
        # exponents positive, fabric and friction plateaus non-negative, a* > 0, 0 < nu_c < 1
        pst = np.geomspace(1e-4, 3e-2, 60)
        for f, y in ((fits.fit_fdev_pstar, 0.01 - (pst / 0.02) ** 0.3),
                     (fits.fit_mu_pstar, 0.02 - (pst / 0.05) ** 0.2)):
            q = f(pst, noisy(rng, y, 0.003), np.full(pst.shape, 0.003))
            if q.ok:
                self.assertGreaterEqual(q.values[0], 0.0)
                self.assertGreater(q.values[2], 0.0)
        nu = np.linspace(0.60, 0.66, 50)
        pk = fits.fit_packing(nu, noisy(rng, 0.4 * (nu - 0.58), 1e-3), np.full(50, 1e-3))
        self.assertGreater(pk.value("a*"), 0)
        self.assertTrue(0 < pk.value("nu_c") < 1)

    def test_x_and_y_errors_beat_y_only(self):
        """On data with noisy x, the effective-variance fit (errors of x and y) is closer to the
        truth than the fit with the errors of y alone, which regression dilution biases; and it
        keeps the y-only result beside it for comparison."""
        rng = np.random.default_rng(RNG_SEED + 14)
        a, nuc, b, mui = 0.4, 0.60, 1.5, 0.02
        nu_t = np.linspace(0.605, 0.625, 60)
        fd_t = np.linspace(0.07, 0.11, 60)
        s_nu, s_ps, s_fd, s_mu = np.full(60, 2e-3), np.full(60, 2e-4), np.full(60, 6e-3), np.full(60, 4e-3)
        both, yonly, bb, by = [], [], [], []
        for _ in range(40):
            nu, ps = noisy(rng, nu_t, s_nu), noisy(rng, a * (nu_t - nuc), s_ps)
            r2 = fits.fit_packing(nu, ps, s_ps, s_nu)
            r1 = fits.fit_packing(nu, ps, s_ps, None)
            self.assertIn("effective variance", r2.method)
            self.assertIn("y_errors_only", r2.extra)
            self.assertAlmostEqual(r2.extra["y_errors_only"]["a*"]["value"], r1.value("a*"), places=6)
            both.append(r2.value("a*"))
            yonly.append(r1.value("a*"))
            fd, mu = noisy(rng, fd_t, s_fd), noisy(rng, mui + b * fd_t, s_mu)
            bb.append(fits.fit_mu_fdev(fd, mu, s_mu, s_fd).value("b"))
            by.append(fits.fit_mu_fdev(fd, mu, s_mu, None).value("b"))
        self.assertLess(abs(np.mean(both) - a), abs(np.mean(yonly) - a))
        self.assertLess(abs(np.mean(both) - a), 0.1 * a)
        self.assertLess(abs(np.mean(bb) - b), abs(np.mean(by) - b))
        self.assertLess(abs(np.mean(bb) - b), 0.1 * b)

    def test_errors_of_x_in_a_power_law(self):
        rng = np.random.default_rng(RNG_SEED + 15)
        pst = np.geomspace(1e-4, 3e-2, 100)
        sx = 0.05 * pst
        truth = {"mu_r": 0.32, "p*_sigma": 0.12, "beta1": 0.5}
        y = 0.32 - (noisy(rng, pst, sx) / 0.12) ** 0.5  # the noise enters through x
        r = fits.fit_mu_pstar(pst, noisy(rng, y, 0.003), np.full(pst.shape, 0.003), sigma_p_star=sx)
        self.assertTrue(r.drawable, r.reasons)
        for k, v in truth.items():
            self.assertLess(abs(r.value(k) - v), 3 * r.error(k), f"{k}: {r.value(k)} +- {r.error(k)}")
        self.assertLess(abs(r.chi2_red - 1), 0.5)


    def test_points_without_a_stated_error_are_left_out_and_counted(self):
        """sbdem states NaN where blocking cannot trust an error: such points are no data for a
        weighted fit, and the fit says how many it left out."""
        rng = np.random.default_rng(RNG_SEED + 16)
        fd = np.linspace(0.05, 0.12, 40)
        s = np.full(40, 0.004)
        s[:5] = np.nan
        sx = np.full(40, 0.002)
        sx[5:8] = np.nan
        r = fits.fit_mu_fdev(fd, noisy(rng, 0.02 + 1.5 * fd, 0.004), s, sx)
        self.assertTrue(r.ok, r.message)
        self.assertEqual(r.n, 32)
        self.assertEqual(r.extra["left_out_error_not_stated"], 8)

    def test_mostly_unstated_errors_fit_that_axis_unweighted(self):
        """nu's error is NaN in most bins of a single run (quenched structure: no plateau):
        leaving those bins out would fit the few with a plateau; instead that axis is fitted
        unweighted, every point kept, the errors from the scatter, and the fit says so."""
        rng = np.random.default_rng(RNG_SEED + 17)
        nu = np.linspace(0.60, 0.64, 40)
        s_nu = np.full(40, np.nan)
        s_nu[:6] = 0.001  # 85 % unstated
        ps = noisy(rng, 0.5 * (nu - 0.585), 2e-4)
        s_ps = np.full(40, 2e-4)
        r = fits.fit_packing(nu, ps, s_ps, s_nu)
        self.assertTrue(r.ok, r.message)
        self.assertEqual(r.n, 40)
        self.assertNotIn("left_out_error_not_stated", r.extra)
        self.assertIn("errors of x are not stated", r.extra["errors_not_used"])
        self.assertLess(abs(r.value("nu_c") - 0.585), 4 * r.error("nu_c"))
        # all of y's errors unstated too: the fit is unweighted and its errors from residuals
        r2 = fits.fit_packing(nu, ps, np.full(40, np.nan), s_nu)
        self.assertTrue(r2.ok, r2.message)
        self.assertEqual(r2.n, 40)
        self.assertFalse(r2.weighted)
        self.assertLess(abs(r2.value("a*") - 0.5), 4 * r2.error("a*"))


class Robustness(unittest.TestCase):
    def test_too_few_points(self):
        for f, args in ((fits.fit_origin_line, ([1.0], [0.3])),
                        (fits.fit_mu_kappa, ([1e-4, 1e-3], [0.3, 0.29])),
                        (fits.fit_mu_pstar, ([1e-4, 1e-3, 1e-2], [0.3, 0.29, 0.2])),
                        (fits.fit_packing, ([0.6, 0.61], [1e-3, 2e-3])),
                        (fits.fit_fdev_pstar, ([], [])),
                        (fits.fit_mu_fdev, ([0.1], [0.3])),
                        (fits.fit_mu_I, ([0.1, 0.2], [0.3, 0.4])),
                        (fits.fit_fdev_I, ([0.1], [0.1]))):
            r = f(*args)
            self.assertFalse(r.ok, f.__name__)
            self.assertIn("too few", r.message)
        r = fits.fit_mu_log([1e-3, 1e-2], [0.2, 0.19], 0.18)
        self.assertFalse(r.ok)

    def test_degenerate_data(self):
        x = np.full(10, 0.6)
        self.assertFalse(fits.fit_packing(x, np.linspace(0, 1, 10)).ok)
        self.assertFalse(fits.fit_mu_I(np.full(10, 0.1), np.linspace(0, 1, 10)).ok)
        # increasing data: no decreasing power law
        q = np.geomspace(1e-4, 1e-2, 20)
        r = fits.fit_mu_pstar(q, 0.2 + q ** 0.5)
        self.assertFalse(r.ok)
        self.assertTrue(r.message)
        # NaN and inf everywhere
        r = fits.fit_mu_I(np.full(10, np.nan), np.full(10, np.inf))
        self.assertFalse(r.ok)
        self.assertFalse(fits.fit_origin_line(np.zeros(5), np.zeros(5)).ok)
        self.assertFalse(fits.fit_mu_log(q, 0.2 + 0 * q, None).ok)


if __name__ == "__main__":
    unittest.main(verbosity=2)
