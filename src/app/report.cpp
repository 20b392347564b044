// The info page (with the speed measured by rate_probe) and the JSON blocks of run.json, both
// from DerivedParameters.
#include "sbdem/app/report.hpp"

#include <algorithm>
#include <cmath>

#include "sbdem/averaging/toroidal_grid.hpp"
#include "sbdem/geometry/split_bottom.hpp"

namespace sbdem {

constexpr double kTypicalSettleTime_s = 0.6;  // s, settling of the demo cell (measured 0.58 s)

double memory_per_particle_bytes() {
  const double pairs_per_particle = 7.0;   // listed pairs (contacts and skin) per particle
  const double pair_bytes = 2 * 4 + 1 + sizeof(Vec3) + 4 * sizeof(Vec3) + 2 * 4;  // list, spring, sides, rows
  const double ghost_share = 0.2;          // ghosts per owned particle at moderate rank counts
  return (1.0 + ghost_share) * ParticleStore::bytes_per_particle() + pairs_per_particle * pair_bytes;
}

JsonValue parameters_json(const Scene& s, const DerivedParameters& d) {
  JsonValue j = JsonValue::object();
  j.set("density_kg_m3", s.material.density_kg_m3);
  j.set("radius_mean_m", d.radius_mean_m).set("radius_min_m", d.radius_min_m);
  j.set("radius_max_m", d.radius_max_m).set("mass_mean_kg", d.mass_mean_kg);
  j.set("k_n_N_m", d.contact.k_n).set("eta_n_kg_s", d.contact.eta_n);
  j.set("k_t_N_m", d.contact.k_t).set("eta_t_kg_s", d.contact.eta_t);
  j.set("mu_p", d.contact.mu_p).set("restitution", s.material.restitution);
  j.set("t_c_s", d.contact_time_s).set("t_c_smallest_pair_s", d.contact_time_min_s);
  j.set("dt_s", d.dt_s).set("dt_fraction", s.time.dt_fraction);
  j.set("steps_per_contact_smallest_pair", d.steps_per_contact_min);
  j.set("skin_m", d.skin_m).set("gravity_m_s2", d.gravity_m_s2).set("omega_rad_s", d.omega_rad_s);
  j.set("T_k_s", d.T_k_s).set("T_eta_s", d.T_eta_s).set("T_g_s", d.T_g_s);
  j.set("T_Omega_s", d.T_omega_s).set("kappa_g", d.kappa_g).set("kappa", d.kappa);
  j.set("steps", d.steps).set("duration_s", d.duration_s);
  return j;
}

JsonValue energies_json(const Energies& e) {
  JsonValue j = JsonValue::object();
  j.set("kinetic_translational_J", e.kinetic_translational);
  j.set("kinetic_rotational_J", e.kinetic_rotational);
  j.set("potential_gravity_J", e.potential_gravity);
  j.set("elastic_J", e.elastic).set("total_J", e.total());
  return j;
}

JsonValue energy_balance_json(const EnergyBalance& b, const std::string& phase) {
  JsonValue j = JsonValue::object();
  j.set("phase", phase);
  j.set("start_total_J", b.start.total()).set("now_total_J", b.now.total());
  j.set("work_walls_J", b.work_walls_J);
  j.set("dissipated_damping_J", b.dissipated_damping_J);
  j.set("dissipated_sliding_J", b.dissipated_sliding_J);
  j.set("residual_J", b.residual_J()).set("relative_error", b.relative_error());
  j.set("definition",
        "residual = (E_now - E_start) - W_walls + D_damping + D_sliding, E = kinetic + "
        "gravity + elastic of the free particles and their contacts; relative to |E_now - "
        "E_start| + |W_walls| + D + kinetic and elastic energy now");
  return j;
}

JsonValue band_centre_json(const BandCentre& b) {
  JsonValue j = JsonValue::object();
  j.set("found", b.found);
  if (!b.found) return j;
  j.set("r_m", b.r_m).set("z_m", b.z_m).set("blocks", b.blocks);
  j.set("mu", b.mu).set("mu_stderr", b.mu_stderr);
  j.set("p_Pa", b.p_Pa).set("p_stderr_Pa", b.p_stderr_Pa);
  j.set("nu", b.nu).set("nu_stderr", b.nu_stderr);
  j.set("mu_neff", b.mu_neff).set("p_neff", b.p_neff).set("nu_neff", b.nu_neff);
  j.set("gammadot_1_s", b.gammadot_1_s).set("I", b.I);
  return j;
}

std::string progress_errors(const EnergyBalance& b, const BandCentre* band) {
  char buf[200];
  std::snprintf(buf, sizeof buf, "  Ebal %+.1e", b.relative_error());
  std::string s = buf;
  if (band == nullptr || !band->found) return s;
  std::snprintf(buf, sizeof buf, "  band mu %.3f+-%.3f p %.4g+-%.2g Pa nu %.3f+-%.3f", band->mu,
                band->mu_stderr, band->p_Pa, band->p_stderr_Pa, band->nu, band->nu_stderr);
  return s + buf;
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

}  // namespace

void print_info(const Scene& s, const DerivedParameters& d, const MeasuredRate& rate,
                std::FILE* out) {
  std::fprintf(out, "scene            %s (%s)\n", s.source_path.c_str(),
               s.kind == SceneKind::split_bottom ? "split_bottom" : "particles");
  std::fprintf(out, "radii            mean %.4g m, min %.4g m, max %.4g m\n", d.radius_mean_m,
               d.radius_min_m, d.radius_max_m);
  std::fprintf(out, "masses           mean %.4g kg, smallest %.4g kg\n", d.mass_mean_kg, d.mass_min_kg);
  std::fprintf(out, "contact          k_n %.4g N/m, eta_n %.4g kg/s, k_t %.4g N/m, eta_t %.4g kg/s, mu_p %.4g\n",
               d.contact.k_n, d.contact.eta_n, d.contact.k_t, d.contact.eta_t, d.contact.mu_p);
  std::fprintf(out, "contact time     t_c %.4g s (mean pair), %.4g s (smallest pair)\n",
               d.contact_time_s, d.contact_time_min_s);
  std::fprintf(out, "time step        dt %.4g s = t_c/%g; %.1f steps per contact of the smallest pair\n",
               d.dt_s, s.time.dt_fraction, d.steps_per_contact_min);
  std::fprintf(out, "time scales      T_k %.4g s, T_eta %.4g s, T_g %.4g s, T_Omega %.4g s\n",
               d.T_k_s, d.T_eta_s, d.T_g_s, d.T_omega_s);
  std::fprintf(out, "dimensionless    kappa_g = T_k/T_g = %.4g, kappa = m g/(k_n d) = %.4g\n",
               d.kappa_g, d.kappa);
  std::fprintf(out, "run              %lld steps, %.4g s simulated\n",
               static_cast<long long>(d.steps), d.duration_s);
  const double n = scene_particle_count(s, d);
  std::fprintf(out, "particles        %.0f%s\n", n, s.kind == SceneKind::split_bottom && !s.particles.count
                                                      ? " (from fill_height at the assumed packing fraction)" : "");
  print_grid(s, out);
  print_cost(s, d, n, out);
  std::fprintf(out, "memory           about %.0f bytes per particle, %.3g MB in all\n", memory_per_particle_bytes(),
               n * memory_per_particle_bytes() / 1e6);
  print_time_estimate(s, d, rate, n, out);
}

}  // namespace sbdem
