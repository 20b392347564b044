#!/usr/bin/python3
"""The fitters of tools/sbdem_tools/fits.py recover known parameters.

For every law of SPEC section 6: synthetic data from known parameters with Gaussian noise of
known sigma -> the fit recovers each parameter within 3 of its stated 1-sigma errors, with a
reduced chi-square near 1. Then a coverage check of the stated errors: over many noise
realisations about 68 % of the fits land within 1 sigma of the truth. And the robustness
contract: fits that cannot be done report so and never raise.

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
