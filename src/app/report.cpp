// The info page (with the speed measured by rate_probe) and the JSON blocks of run.json, both
// from DerivedParameters.
#include "sbdem/app/report.hpp"

#include <algorithm>
#include <cmath>

#include "sbdem/app/error_scaling.hpp"
#include "sbdem/app/run_plan.hpp"
#include "sbdem/averaging/toroidal_grid.hpp"
#include "sbdem/core/text.hpp"
#include "sbdem/geometry/split_bottom.hpp"
#include "sbdem/protocol/record.hpp"

namespace sbdem {

constexpr double kTypicalSettleTime_s = 0.6;  // s, settling of the demo cell (measured 0.58 s)

Json parameters_json(const Scene& s, const DerivedParameters& d) {
  return Json{{"density_kg_m3", s.material.density_kg_m3},
              {"radius_mean_m", d.radius_mean_m},
              {"radius_min_m", d.radius_min_m},
              {"radius_max_m", d.radius_max_m},
              {"mass_mean_kg", d.mass_mean_kg},
              {"k_n_N_m", d.contact.k_n},
              {"eta_n_kg_s", d.contact.eta_n},
              {"k_t_N_m", d.contact.k_t},
              {"eta_t_kg_s", d.contact.eta_t},
              {"mu_p", d.contact.mu_p},
              {"restitution", s.material.restitution},
              {"t_c_s", d.contact_time_s},
              {"t_c_smallest_pair_s", d.contact_time_min_s},
              {"dt_s", d.dt_s},
              {"dt_fraction", s.time.dt_fraction},
              {"steps_per_contact_smallest_pair", d.steps_per_contact_min},
              {"skin_m", d.skin_m},
              {"gravity_m_s2", d.gravity_m_s2},
              {"omega_rad_s", d.omega_rad_s},
              {"T_k_s", d.T_k_s},
              {"T_eta_s", d.T_eta_s},
              {"T_g_s", d.T_g_s},
              {"T_Omega_s", d.T_omega_s},
              {"kappa_g", d.kappa_g},
              {"kappa", d.kappa},
              {"steps", d.steps},
              {"duration_s", d.duration_s}};
}

Json energies_json(const Energies& e) {
  Json j = to_json(e);
  j["total_J"] = e.total();
  return j;
}

Json energy_balance_json(const EnergyBalance& b, Phase phase) {
  return Json{{"phase", phase_name(phase)},
              {"start_total_J", b.start.total()},
              {"now_total_J", b.now.total()},
              {"work_walls_J", b.work_walls_J},
              {"dissipated_damping_J", b.dissipated_damping_J},
              {"dissipated_sliding_J", b.dissipated_sliding_J},
              {"residual_J", b.residual_J()},
              {"relative_error", b.relative_error()},
              {"definition",
               "residual = (E_now - E_start) - W_walls + D_damping + D_sliding, E = kinetic + "
               "gravity + elastic of the free particles and their contacts; relative to |E_now - "
               "E_start| + |W_walls| + D + kinetic and elastic energy now"}};
}

Json band_centre_json(const BandCentre& b) {
  if (!b.found) return Json{{"found", false}};
  return Json{{"found", true},
              {"r_m", b.r_m},
              {"z_m", b.z_m},
              {"blocks", b.blocks},
              {"mu", b.mu},
              {"mu_stderr", b.mu_stderr},
              {"p_Pa", b.p_Pa},
              {"p_stderr_Pa", b.p_stderr_Pa},
              {"nu", b.nu},
              {"nu_stderr", b.nu_stderr},
              {"mu_neff", b.mu_neff},
              {"p_neff", b.p_neff},
              {"nu_neff", b.nu_neff},
              {"mu_error", verdict_name(b.mu_error)},
              {"p_error", verdict_name(b.p_error)},
              {"nu_error", verdict_name(b.nu_error)},
              {"error_rule", kBlockingRule},
              {"gammadot_1_s", b.gammadot_1_s},
              {"I", b.I}};
}

namespace {

// "0.181+-0.008", or "0.181+-n/a" where the error is not stated.
std::string with_error(double value, double error, const char* value_format,
                       const char* error_format) {
  std::string s = fmt::format(fmt::runtime(value_format), value) + "+-";
  return s + (std::isfinite(error) ? fmt::format(fmt::runtime(error_format), error) : "n/a");
}

}  // namespace

std::string progress_errors(const EnergyBalance& b, const BandCentre* band) {
  std::string s = fmt::format("  Ebal {:+.1e}", b.relative_error());
  if (band == nullptr || !band->found) return s;
  return s + "  band mu " + with_error(band->mu, band->mu_stderr, "{:.3f}", "{:.3f}") + " p " +
         with_error(band->p_Pa, band->p_stderr_Pa, "{:.4g}", "{:.2g}") + " Pa nu " +
         with_error(band->nu, band->nu_stderr, "{:.3f}", "{:.3f}");
}

namespace {

void print_cost(const Scene& s, const DerivedParameters& d, double n, std::FILE* out) {
  const double work = n * static_cast<double>(d.steps);
  if (s.kind == SceneKind::split_bottom) {
    // Settling took about 0.6 s of simulated time in the demo cell (k_n 100, g 9.81): the fall
    // and the decay of the bouncing; the steps follow from dt (stiffer contacts: more steps).
    const double settle_s = std::min(kTypicalSettleTime_s, s.preparation.settle_max_s);
    std::fprintf(
        out,
        "cost             %.3g particle-steps (shear phase; settling adds about %.3g steps, "
        "%.2g s simulated, unless [preparation] packing is given)\n",
        work, std::ceil(settle_s / d.dt_s), settle_s);
  } else {
    std::fprintf(out, "cost             %.3g particle-steps\n", work);
  }
}

void print_grid(const Scene& s, std::FILE* out) {
  if (!s.averaging.enabled) return;
  if (s.kind != SceneKind::split_bottom) {
    std::fprintf(
        out,
        "averaging        dr %.4g m, dz %.4g m (each rounded to tile its extent at the start)\n",
        s.averaging.dr_m, s.averaging.dz_m);
    return;
  }
  const GeometrySpec& g = s.geometry;
  const ToroidalGrid grid =
      ToroidalGrid::from_spacing(g.r_inner_m, g.r_outer_m, 0.0, 1.0, s.averaging.dr_m, 1.0, 1.0);
  std::fprintf(out,
               "averaging        dr %.4g m (%d bins; asked %.4g m), dz about %.4g m (rounded to "
               "tile the bed "
               "height at the start of the shear), from %.4g degrees\n",
               grid.dr(), grid.nr, s.averaging.dr_m, s.averaging.dz_m, s.averaging.start_degrees);
}

void print_time_estimate(const Scene& s, const DerivedParameters& d, const MeasuredRate& rate,
                         double n, std::FILE* out) {
  double steps = static_cast<double>(d.steps);
  if (s.kind == SceneKind::split_bottom && s.preparation.packing.empty())
    steps += std::ceil(std::min(kTypicalSettleTime_s, s.preparation.settle_max_s) / d.dt_s);
  const double t = rate.seconds(n, steps);
  std::fprintf(out,
               "speed            %.3g particle-steps/s measured now on %d rank%s (this machine as "
               "loaded now): %lld steps of %s",
               rate.particle_steps_per_s, rate.ranks, rate.ranks == 1 ? "" : "s",
               static_cast<long long>(rate.steps), rate.what.c_str());
  if (rate.rebuild_every_steps > 0.0)
    std::fprintf(out, "; a list rebuild (%.3g s) every %.0f steps", rate.rebuild_s,
                 rate.rebuild_every_steps);
  std::fprintf(out, "\n");
  std::fprintf(out,
               "time estimate    %.3g s (%.3g h) on %d rank%s%s; %.3g h on 64 ranks if it scales; "
               "snapshots and averaging add a few %%\n",
               t, t / 3600.0, rate.ranks, rate.ranks == 1 ? "" : "s",
               rate.ranks == 1 ? ", about half on 2" : "", t * rate.ranks / 64.0 / 3600.0);
}

// The band centre's errors expected for the scene's window (split_bottom with averaging).
void print_expected_errors(const Scene& s, const DerivedParameters& d, std::FILE* out) {
  const double w = averaging_window_degrees(s, d), n = band_particles_per_bin(s, d);
  if (!(w > 0.0) || !(n > 0.0)) return;
  const ExpectedErrors e = expected_errors(w, n);
  std::fprintf(
      out,
      "expected error   band centre, 1 sigma, for the %.4g-degree window at about %.3g "
      "particles per bin: mu +-%.2g %%, p +-%.2g %%, nu +-%.2g\n"
      "                 (from %s; within about 30 %%, nu's a factor 2; p's time error only: "
      "packings of one count also differ in bed height)\n"
      "                 mu +-1 %% would need about %.3g degrees; an error is stated once "
      "its window holds 32 independent samples\n",
      w, n, 100.0 * e.rel_mu, 100.0 * e.rel_p, e.nu, kErrorScaling, window_for_rel_error(0.01, n));
  const double target = s.averaging.target_rel_error;
  if (target > 0.0)
    std::fprintf(out,
                 "                 averaging.target_rel_error %g: about %.3g degrees of window "
                 "expected (the run ends there once band mu's stated error is that small)\n",
                 target, window_for_rel_error(target, n));
}

}  // namespace

void print_derived(const Scene& s, const DerivedParameters& d, std::FILE* out) {
  std::fprintf(out, "scene            %s (%s)\n", s.source_path.c_str(),
               s.kind == SceneKind::split_bottom ? "split_bottom" : "particles");
  std::fprintf(out, "radii            mean %.4g m, min %.4g m, max %.4g m\n", d.radius_mean_m,
               d.radius_min_m, d.radius_max_m);
  std::fprintf(out, "masses           mean %.4g kg, smallest %.4g kg\n", d.mass_mean_kg,
               d.mass_min_kg);
  std::fprintf(
      out,
      "contact          k_n %.4g N/m, eta_n %.4g kg/s, k_t %.4g N/m, eta_t %.4g kg/s, mu_p %.4g\n",
      d.contact.k_n, d.contact.eta_n, d.contact.k_t, d.contact.eta_t, d.contact.mu_p);
  if (d.contact.law == ContactLawKind::hertz_mindlin)
    std::fprintf(out,
                 "hertz_mindlin    E* %.4g Pa, G* %.4g Pa, 2 sqrt(5/6) |beta| %.4g; k_n, k_t, eta: "
                 "the equivalent linear law at the peak of a mean pair's impact at %.4g m/s\n",
                 d.contact.hertz.e_star_Pa, d.contact.hertz.g_star_Pa,
                 d.contact.hertz.damping_factor, d.contact.hertz.impact_speed_m_s);
  if (d.contact.rolling.on()) {
    const double lever = d.contact.rolling.mu_r * 0.5 * d.radius_mean_m;  // mu_r R*, mean pair
    std::fprintf(out,
                 "rolling          mu_r %.4g, damping ratio %.4g; k_r 2.25 k_n (mu_r R*)^2 = %.4g "
                 "N m/rad for a mean pair, its torque cut at mu_r R* |F_n|\n",
                 d.contact.rolling.mu_r, d.contact.rolling.damping_ratio,
                 2.25 * d.contact.k_n * lever * lever);
  }
  std::fprintf(out, "contact time     t_c %.4g s (mean pair), %.4g s (smallest pair)\n",
               d.contact_time_s, d.contact_time_min_s);
  std::fprintf(out,
               "time step        dt %.4g s = t_c/%g; %.1f steps per contact of the smallest pair\n",
               d.dt_s, s.time.dt_fraction, d.steps_per_contact_min);
  std::fprintf(out, "time scales      T_k %.4g s, T_eta %.4g s, T_g %.4g s, T_Omega %.4g s\n",
               d.T_k_s, d.T_eta_s, d.T_g_s, d.T_omega_s);
  std::fprintf(out, "dimensionless    kappa_g = T_k/T_g = %.4g, kappa = m g/(k_n d) = %.4g\n",
               d.kappa_g, d.kappa);
  std::fprintf(out, "run              %lld steps, %.4g s simulated\n",
               static_cast<long long>(d.steps), d.duration_s);
  const double n = scene_particle_count(s, d);
  std::fprintf(out, "particles        %.0f%s\n", n,
               s.kind == SceneKind::split_bottom && !s.particles.count
                   ? " (from fill_height at the assumed packing fraction)"
                   : "");
  print_grid(s, out);
  print_cost(s, d, n, out);
  std::fprintf(out, "memory           about %.0f bytes per particle, %.3g MB in all\n",
               memory_per_particle_bytes(), n * memory_per_particle_bytes() / 1e6);
}

void print_info(const Scene& s, const DerivedParameters& d, const MeasuredRate& rate,
                std::FILE* out) {
  print_derived(s, d, out);
  print_time_estimate(s, d, rate, scene_particle_count(s, d), out);
  print_expected_errors(s, d, out);
}

}  // namespace sbdem
