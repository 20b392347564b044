// Whether a checkpoint or a prepared packing can continue a scene (see the header): the
// scene's physics keys, as text in a fixed order, against those of the file's own scene (the
// scene as run it carries); then the clock, the particle count, the walls and the averaging
// grid. Keys that may change on a restart (run length, output, parallel, allow_unsettled)
// are compared too, but only to tell the user what the continued run does differently.
#include "sbdem/app/compatibility.hpp"

#include <algorithm>
#include <cstdio>
#include <optional>
#include <tuple>
#include <utility>

#include "sbdem/app/setup.hpp"
#include "sbdem/core/text.hpp"
#include "sbdem/geometry/split_bottom.hpp"
#include "sbdem/io/scene_file.hpp"

namespace sbdem {

namespace {


// The keys that decide a run's trajectory, as (name, value) text.
std::vector<std::pair<std::string, std::string>> physics_keys(const Scene& s) {
  std::vector<std::pair<std::string, std::string>> k;
  const MaterialSpec& m = s.material;
  k.emplace_back("scene.kind", s.kind == SceneKind::split_bottom ? "split_bottom" : "particles");
  k.emplace_back("scene.seed", std::to_string(s.seed));
  k.emplace_back("material.density", shortest(m.density_kg_m3));
  k.emplace_back("material.stiffness", shortest(m.stiffness_N_m));
  k.emplace_back("material.restitution", shortest(m.restitution));
  k.emplace_back("material.friction", shortest(m.friction));
  k.emplace_back("material.tangential_stiffness_ratio", shortest(m.tangential_stiffness_ratio));
  k.emplace_back("material.tangential_damping_ratio", shortest(m.tangential_damping_ratio));
  k.emplace_back("gravity.g", shortest(s.gravity_m_s2));
  k.emplace_back("time.dt_fraction", shortest(s.time.dt_fraction));
  k.emplace_back("time.spinup_degrees", shortest(s.time.spinup_degrees));
  const GeometrySpec& g = s.geometry;
  k.emplace_back("geometry.r_inner", shortest(g.r_inner_m));
  k.emplace_back("geometry.r_split", shortest(g.r_split_m));
  k.emplace_back("geometry.r_outer", shortest(g.r_outer_m));
  k.emplace_back("geometry.sector_degrees", shortest(g.sector_degrees));
  k.emplace_back("geometry.rotation_hz", shortest(g.rotation_hz));
  k.emplace_back("geometry.fill_height", shortest(g.fill_height_m));
  k.emplace_back("particles.radius_mean", shortest(s.particles.radius_mean_m));
  k.emplace_back("particles.radius_ratio", shortest(s.particles.radius_ratio));
  k.emplace_back("particles.count", s.particles.count ? std::to_string(*s.particles.count) : "-");
  k.emplace_back("particles.file", s.particles.file);
  // Particles of a file are the file's (the checkpoint's own scene names it, unread).
  for (std::size_t i = 0; s.particles.file.empty() && i < s.particles.list.size(); ++i) {
    const ParticleEntry& p = s.particles.list[i];
    k.emplace_back("particles.list[" + std::to_string(i) + "]",
                   shortest(p.position_m) + shortest(p.velocity_m_s) + shortest(p.angular_velocity_rad_s) +
                       shortest(p.radius_m) + (p.fixed ? "fixed" : ""));
  }
  if (s.particles.file.empty())
    k.emplace_back("particles.list (entries)", std::to_string(s.particles.list.size()));
  for (std::size_t i = 0; i < s.walls.size(); ++i) {
    const WallEntry& w = s.walls[i];
    k.emplace_back("walls[" + std::to_string(i) + "]", w.kind + shortest(w.point_m) + shortest(w.normal) +
                                                           shortest(w.velocity_m_s) +
                                                           shortest(w.radius_m) + w.side);
  }
  k.emplace_back("walls (entries)", std::to_string(s.walls.size()));
  k.emplace_back("neighbors.skin_fraction", shortest(s.neighbors.skin_fraction));
  const PreparationSpec& p = s.preparation;
  k.emplace_back("preparation.settle_ke_fraction", shortest(p.settle_ke_fraction));
  k.emplace_back("preparation.settle_max", shortest(p.settle_max_s));
  k.emplace_back("preparation.shell_radii", shortest(p.shell_radii));
  k.emplace_back("preparation.fill_fraction", shortest(p.fill_fraction));
  k.emplace_back("preparation.packing", p.packing);
  return k;
}

std::string first_difference(const Scene& a, const Scene& b, const std::vector<std::string>& only) {
  const auto ka = physics_keys(a), kb = physics_keys(b);
  for (std::size_t i = 0; i < std::min(ka.size(), kb.size()); ++i) {
    if (!only.empty() && std::find(only.begin(), only.end(), ka[i].first) == only.end()) continue;
    if (ka[i] != kb[i])
      return ka[i].first == kb[i].first
                 ? ka[i].first + " is " + ka[i].second + " in the scene but " + kb[i].second +
                       " in the file's scene"
                 : "the scene's " + ka[i].first + " differs from the file's scene";
  }
  if (only.empty() && ka.size() != kb.size())
    return "the particle list or walls differ from the file's scene";
  return "";
}

// The averaging grid cannot change on a restart: the accumulators in the checkpoint are
// bins of its grid.
std::string grid_mismatch(const Scene& scene, const Scene& own, const Checkpoint& c) {
  if (c.extra.empty() || !own.averaging.enabled || !scene.averaging.enabled) return "";
  for (const auto& [key, a, b] :
       {std::tuple{"averaging.dr", scene.averaging.dr_m, own.averaging.dr_m},
        std::tuple{"averaging.dz", scene.averaging.dz_m, own.averaging.dz_m}})
    if (a != b)
      return std::string(key) + " is " + shortest(a) + " in the scene but " + shortest(b) +
             " in the file's scene: the fields averaged so far are on its grid, which cannot "
             "change on a restart (start a new run for another grid)";
  if (scene.averaging.binning != own.averaging.binning)
    return "averaging.binning is \"" + scene.averaging.binning + "\" in the scene but \"" +
           own.averaging.binning +
           "\" in the file's scene: the fields averaged so far were shared among the bins that "
           "way, which cannot change on a restart";
  return "";
}

// The keys a restart may change, as (name, value) text.
std::vector<std::pair<std::string, std::string>> run_keys(const Scene& s) {
  const auto opt = [](const std::optional<double>& v) { return v ? shortest(*v) : "not set"; };
  return {{"time.duration", opt(s.time.duration_s)},
          {"time.rotation_degrees", opt(s.time.rotation_degrees)},
          {"time.steps", s.time.steps ? std::to_string(*s.time.steps) : "not set"},
          {"time.allow_unstable_dt", s.time.allow_unstable_dt ? "true" : "false"},
          {"preparation.allow_unsettled", s.preparation.allow_unsettled ? "true" : "false"},
          {"averaging (section)", s.averaging.enabled ? "present" : "absent"},
          {"averaging.start_degrees", shortest(s.averaging.start_degrees)},
          {"averaging.interval", shortest(s.averaging.interval_s)},
          {"output.snapshot_interval", shortest(s.output.snapshot_interval_s)},
          {"output.checkpoint_interval", shortest(s.output.checkpoint_interval_s)},
          {"output.wall_limit", shortest(s.output.wall_limit_s)},
          {"parallel.decomposition", s.parallel.decomposition}};
}

}  // namespace

std::string restart_mismatch(const Scene& scene, const Checkpoint& c) {
  const std::string& ph = c.info.phase;
  const bool split = scene.kind == SceneKind::split_bottom;
  if (split ? !(ph == "settle" || ph == "resettle" || ph == "prepared" || ph == "shear")
            : ph != "run")
    return "its phase \"" + ph + "\" is not one a " + (split ? "split_bottom" : "particles") +
           " scene has";
  Scene own;
  try {
    own = checkpoint_scene(c);
  } catch (const InputError& e) {
    return std::string("its scene does not read any more: ") + e.what();
  }
  std::string diff = first_difference(scene, own, {});
  if (!diff.empty())
    return diff +
           " (a restart continues the same run; see [preparation] packing to change physics)";
  const std::vector<double>* dt = find_array(c.protocol, "dt_s");
  const DerivedParameters d = derive_parameters(scene);
  if (dt == nullptr || dt->size() != 1 || (*dt)[0] != d.dt_s)
    return "its time step differs from the scene's dt " + shortest(d.dt_s) + " s";
  if (scene.kind == SceneKind::particles && c.particles.size() != scene.particles.list.size())
    return "it holds " + std::to_string(c.particles.size()) + " particles, the scene lists " +
           std::to_string(scene.particles.list.size());
  const std::size_t walls = scene.kind == SceneKind::particles
                                ? scene.walls.size()
                                : split_bottom_walls(scene.geometry, 0.0).size();
  if (c.springs.walls.size() != walls)
    return "it has springs for " + std::to_string(c.springs.walls.size()) +
           " walls, the scene has " + std::to_string(walls);
  return grid_mismatch(scene, own, c);
}

std::string packing_mismatch(const Scene& scene, const Checkpoint& c) {
  if (scene.kind != SceneKind::split_bottom)
    return "only split_bottom scenes start from a prepared packing";
  if (c.info.phase != "prepared")
    return "it is not a prepared packing (phase \"" + c.info.phase + "\", expected \"prepared\")";
  Scene own;
  try {
    own = checkpoint_scene(c);
  } catch (const InputError& e) {
    return std::string("its scene does not read any more: ") + e.what();
  }
  if (own.kind != SceneKind::split_bottom) return "it is not a split_bottom packing";
  const std::string diff = first_difference(
      scene, own,
      {"geometry.r_inner", "geometry.r_split", "geometry.r_outer", "geometry.sector_degrees",
       "material.density", "particles.radius_mean", "particles.radius_ratio"});
  if (!diff.empty()) return diff + " (a packing fits only the cell and particles it was made for)";
  if (c.springs.walls.size() != split_bottom_walls(scene.geometry, 0.0).size())
    return "it has springs for another number of walls";
  return "";
}

Scene checkpoint_scene(const Checkpoint& c) {
  return parse_scene(c.info.scene_text, c.path + ":/run/scene");
}

std::vector<std::string> restart_notes(const Scene& scene, const Checkpoint& c) {
  std::vector<std::string> notes;
  Scene own;
  try {
    own = checkpoint_scene(c);
  } catch (const InputError&) {
    return notes;  // restart_mismatch says why
  }
  const auto a = run_keys(scene), b = run_keys(own);
  for (std::size_t i = 0; i < a.size(); ++i)
    if (a[i].second != b[i].second)
      notes.push_back(scene.source_path + ": " + a[i].first + " is " + a[i].second +
                      " here but was " + b[i].second + " in the run of " + c.path +
                      ": the continued run uses " + a[i].second);
  return notes;
}

}  // namespace sbdem
