// Whether a checkpoint or a prepared packing can continue a scene (see the header): the scene
// schema's keys, each under its OnRestart rule, as text (the schema's own value getters, in
// schema order) against the same keys of the file's own scene (the scene as run it carries);
// then the protocol record, the clock, the particle count and the walls. The keys a restart
// may change are compared too, but only to tell the user what the continued run does
// differently.
#include "sbdem/protocol/compatibility.hpp"

#include <algorithm>
#include <functional>
#include <utility>

#include "sbdem/averaging/toroidal.hpp"
#include "sbdem/core/text.hpp"
#include "sbdem/geometry/split_bottom.hpp"
#include "sbdem/io/scene_file.hpp"
#include "sbdem/model/derived.hpp"
#include "sbdem/protocol/phase.hpp"
#include "sbdem/protocol/record.hpp"
#include "sbdem/scene/schema.hpp"

namespace sbdem {

namespace {

struct KeyText {
  std::string name;   // "material.friction", "walls[1].point", "walls (entries)"
  std::string value;  // TOML text, "not set", "present" / "absent"
  bool operator==(const KeyText&) const = default;
};

// The keys of the scene whose rule passes `wanted`, as text in schema order: for an array of
// tables its number of entries first, then each entry's keys; for an optional section whose
// keys are wanted, whether it is there.
std::vector<KeyText> keys_of(const Scene& s, const std::function<bool(OnRestart)>& wanted) {
  std::vector<KeyText> out;
  for (const SectionSpec& sec : scene_schema()) {
    if (!kind_uses(sec.kinds, s.kind)) continue;
    std::vector<const KeySpec*> keys;
    for (const KeySpec& k : sec.keys)
      if (k.type != KeyType::tables && kind_uses(k.kinds, s.kind) && wanted(k.on_restart))
        keys.push_back(&k);
    if (keys.empty()) continue;
    const std::string name(sec.name);
    if (sec.present)
      out.push_back({name + " (section)", section_present(sec, s) ? "present" : "absent"});
    const std::size_t n = section_entries(sec, s);
    if (sec.tables) out.push_back({name + " (entries)", std::to_string(n)});
    for (std::size_t e = 0; e < n; ++e)
      for (const KeySpec* k : keys) {
        const std::string where = sec.tables ? name + "[" + std::to_string(e) + "]" : name;
        out.push_back({where + "." + std::string(k->name), k->value(s, e).value_or("not set")});
      }
  }
  return out;
}

bool decides_run(OnRestart r) {
  return r == OnRestart::same_run || r == OnRestart::same_cell;
}

std::string first_difference(const Scene& a, const Scene& b,
                             const std::function<bool(OnRestart)>& wanted) {
  const std::vector<KeyText> ka = keys_of(a, wanted), kb = keys_of(b, wanted);
  for (std::size_t i = 0; i < std::min(ka.size(), kb.size()); ++i) {
    if (ka[i] == kb[i]) continue;
    return ka[i].name == kb[i].name
               ? ka[i].name + " is " + ka[i].value + " in the scene but " + kb[i].value +
                     " in the file's scene"
               : "the scene's " + ka[i].name + " differs from the file's scene";
  }
  if (ka.size() != kb.size()) return "the particle list or walls differ from the file's scene";
  return "";
}

// The averaging grid cannot change on a restart: the accumulators in the checkpoint are
// bins of its grid.
std::string grid_mismatch(const Scene& scene, const Scene& own, const Checkpoint& c) {
  if (c.extra.empty() || !own.averaging.enabled || !scene.averaging.enabled) return "";
  const std::string diff =
      first_difference(scene, own, [](OnRestart r) { return r == OnRestart::grid; });
  if (diff.empty()) return "";
  return diff +
         ": the fields averaged so far are on its grid, shared among the bins that way, which "
         "cannot change on a restart (start a new run for another grid)";
}

// The value of the key `name` ("averaging.start_degrees") as text, "not set" when unset.
std::string key_text(const Scene& s, const std::string& name) {
  for (const KeyText& k : keys_of(s, [](OnRestart) { return true; }))
    if (k.name == name) return k.value;
  return "not set";
}

// The window keys cannot change once the checkpoint's fields hold samples: they would mix
// samples of two windows (start_degrees), two sampling rates the blocking takes as one series
// (interval) or two bulk zones (wall_margin).
std::string window_mismatch(const Scene& scene, const Scene& own, const Checkpoint& c) {
  if (c.extra.empty() || !own.averaging.enabled || !scene.averaging.enabled) return "";
  const std::int64_t samples = samples_averaged(c.extra);
  if (samples <= 0) return "";
  for (const char* key :
       {"averaging.start_degrees", "averaging.interval", "averaging.wall_margin"}) {
    const std::string here = key_text(scene, key), there = key_text(own, key);
    if (here == there) continue;
    return std::string(key) + " is " + here + " here but " + there +
           " in the file's run, whose fields already hold " + std::to_string(samples) +
           " samples: a restart cannot change the averaging window (the fields would mix two "
           "windows); continue with " +
           (there == "not set" ? "it unset" : there) +
           ", or start a new window from this checkpoint in a new directory: sbdem run SCENE "
           "--restart " +
           c.path + " --new-window --out NEW_DIR";
  }
  return "";
}

// A restart whose run ends before the checkpoint's step would end at once, "completed".
std::string run_end_mismatch(const Scene& scene, const Checkpoint& c, const DerivedParameters& d) {
  const std::optional<Phase> phase = phase_from_name(c.info.phase);
  const Phase main = scene.kind == SceneKind::split_bottom ? Phase::shear : Phase::run;
  if (!phase || *phase != main) return "";
  const std::int64_t done = c.info.step - c.info.phase_start_step;
  if (done <= d.steps) return "";
  const std::string key = scene.time.steps        ? "time.steps"
                          : scene.time.duration_s ? "time.duration"
                                                  : "time.rotation_degrees";
  return key + " " + key_text(scene, key) + " ends the " + phase_name(main) + " phase after " +
         std::to_string(d.steps) + " steps, but the checkpoint is " + std::to_string(done) +
         " steps into it: nothing to continue (give a longer run)";
}

}  // namespace

std::string restart_mismatch(const Scene& scene, const Checkpoint& c, bool new_window) {
  const std::optional<Phase> phase = phase_from_name(c.info.phase);
  const bool split = scene.kind == SceneKind::split_bottom;
  const bool fits = phase && (split ? *phase != Phase::run : *phase == Phase::run);
  if (!fits)
    return "its phase \"" + c.info.phase + "\" is not one a " + kind_name(scene.kind) +
           " scene has";
  Scene own;
  try {
    own = checkpoint_scene(c);
  } catch (const InputError& e) {
    return std::string("its scene does not read any more: ") + e.what();
  }
  const std::string diff = first_difference(scene, own, decides_run);
  if (!diff.empty())
    return diff +
           " (a restart continues the same run; see [preparation] packing to change physics)";
  if (const std::string p = protocol_problem(c); !p.empty()) return p;
  const DerivedParameters d = derive_parameters(scene);
  if ((*find_array(c.protocol, "dt_s"))[0] != d.dt_s)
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
  if (const std::string e = run_end_mismatch(scene, c, d); !e.empty()) return e;
  if (new_window) return "";
  if (const std::string g = grid_mismatch(scene, own, c); !g.empty()) return g;
  return window_mismatch(scene, own, c);
}

std::string packing_mismatch(const Scene& scene, const Checkpoint& c) {
  if (scene.kind != SceneKind::split_bottom)
    return "only split_bottom scenes start from a prepared packing";
  if (c.info.phase != phase_name(Phase::prepared))
    return "it is not a prepared packing (phase \"" + c.info.phase + "\", expected \"prepared\")";
  Scene own;
  try {
    own = checkpoint_scene(c);
  } catch (const InputError& e) {
    return std::string("its scene does not read any more: ") + e.what();
  }
  if (own.kind != SceneKind::split_bottom) return "it is not a split_bottom packing";
  const std::string diff =
      first_difference(scene, own, [](OnRestart r) { return r == OnRestart::same_cell; });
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
  const auto changing = [](OnRestart r) { return r == OnRestart::may_change; };
  const std::vector<KeyText> a = keys_of(scene, changing), b = keys_of(own, changing);
  for (std::size_t i = 0; i < std::min(a.size(), b.size()); ++i)
    if (a[i].value != b[i].value)
      notes.push_back(scene.source_path + ": " + a[i].name + " is " + a[i].value +
                      " here but was " + b[i].value + " in the run of " + c.path +
                      ": the continued run uses " + a[i].value);
  return notes;
}

}  // namespace sbdem
