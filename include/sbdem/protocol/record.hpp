// The protocol record: what the run's protocol has done so far beyond the engine state, kept in
// every checkpoint (/protocol) so that a continued run reports and decides exactly as the
// uninterrupted one, and reported in run.json ("protocol", "energy"). Every part is a typed
// struct with one field list (RecordFields<T>::list(): name and member, in order), from which
// come its checkpoint array (the fields as float64 in list order), its JSON object (the
// fields by name, counts as integers and flags as booleans) and the check that a checkpoint's
// array has the length this version reads. The parts of the record itself are listed once,
// in ProtocolRecord::parts().
#pragma once
#include <cstdint>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <variant>
#include <vector>

#include "sbdem/engine/energy.hpp"
#include "sbdem/io/checkpoint.hpp"
#include "sbdem/model/stiffness_ramp.hpp"
#include "sbdem/protocol/phase.hpp"
#include "sbdem/scene/scene.hpp"

namespace sbdem {

// How a settling phase ended.
struct SettleReport {
  std::int64_t steps = 0;          // steps it ran
  double simulated_s = 0.0;        // s, simulated time at its end
  double ke_per_particle_J = 0.0;  // J, mean kinetic energy per particle at its end
  double threshold_J = 0.0;        // J, the criterion (settle_ke_fraction x the energy scale)
  bool settled = false;            // the criterion was met
};

// The prepared packing: the fill's height and bulk packing fraction, the glued shells.
struct PackingReport {
  double fill_height_m = 0.0;          // m, top of the highest free particle
  double packing_fraction_bulk = 0.0;  // 1, free particles away from the walls and surface
  std::int64_t glued_inner = 0, glued_outer = 0;  // particles glued to the cylinders
  std::int64_t glued_bottom_static = 0, glued_bottom_rotating = 0;
};

// The bed is the packing of a LAMMPS data file.
struct ImportReport {
  std::int64_t atoms = 0;
};

// The largest overlap the step checks saw in the main phase (every step's force passes, agreed
// over the ranks), and its step: run.json's errors.max_overlap_over_mean_diameter.
struct OverlapPeak {
  double max_overlap_m = 0.0;
  std::int64_t step = 0;
};

// One field of a part: its name (JSON key; its place in the list is its index in the
// checkpoint array) and its member.
template <class R>
struct Field {
  const char* name;
  std::variant<double R::*, std::int64_t R::*, bool R::*> member;
};

template <class R>
struct RecordFields;  // list(): the fields of R in order

template <>
struct RecordFields<SettleReport> {
  static auto list() {
    using R = SettleReport;
    return std::vector<Field<R>>{{"steps", &R::steps},
                                 {"simulated_s", &R::simulated_s},
                                 {"ke_per_particle_J", &R::ke_per_particle_J},
                                 {"threshold_J", &R::threshold_J},
                                 {"settled", &R::settled}};
  }
};
template <>
struct RecordFields<PackingReport> {
  static auto list() {
    using R = PackingReport;
    return std::vector<Field<R>>{{"fill_height_m", &R::fill_height_m},
                                 {"packing_fraction_bulk", &R::packing_fraction_bulk},
                                 {"glued_inner", &R::glued_inner},
                                 {"glued_outer", &R::glued_outer},
                                 {"glued_bottom_static", &R::glued_bottom_static},
                                 {"glued_bottom_rotating", &R::glued_bottom_rotating}};
  }
};
template <>
struct RecordFields<Energies> {
  static auto list() {
    using R = Energies;
    return std::vector<Field<R>>{{"kinetic_translational_J", &R::kinetic_translational},
                                 {"kinetic_rotational_J", &R::kinetic_rotational},
                                 {"potential_gravity_J", &R::potential_gravity},
                                 {"elastic_J", &R::elastic}};
  }
};
template <>
struct RecordFields<EnergyLedger> {
  static auto list() {
    using R = EnergyLedger;
    return std::vector<Field<R>>{{"dissipated_damping_J", &R::dissipated_damping_J},
                                 {"dissipated_sliding_J", &R::dissipated_sliding_J},
                                 {"work_walls_J", &R::work_walls_J},
                                 {"damping_W", &R::damping_W},
                                 {"sliding_W", &R::sliding_W},
                                 {"walls_W", &R::walls_W}};
  }
};
template <>
struct RecordFields<StiffnessRamp> {
  static auto list() {
    using R = StiffnessRamp;
    return std::vector<Field<R>>{
        {"k_old_N_m", &R::k_old_N_m}, {"start_s", &R::start_s}, {"duration_s", &R::duration_s}};
  }
};
template <>
struct RecordFields<OverlapPeak> {
  static auto list() {
    using R = OverlapPeak;
    return std::vector<Field<R>>{{"max_overlap_m", &R::max_overlap_m}, {"step", &R::step}};
  }
};
template <>
struct RecordFields<ImportReport> {
  static auto list() { return std::vector<Field<ImportReport>>{{"atoms", &ImportReport::atoms}}; }
};

// A part as its checkpoint array, and back (nullopt when the array's length is not the
// list's); as a JSON object.
template <class R>
std::vector<double> to_values(const R& r) {
  std::vector<double> v;
  for (const Field<R>& f : RecordFields<R>::list())
    std::visit([&](auto m) { v.push_back(static_cast<double>(r.*m)); }, f.member);
  return v;
}
template <class R>
std::optional<R> from_values(const std::vector<double>& v) {
  const auto fields = RecordFields<R>::list();
  if (v.size() != fields.size()) return std::nullopt;
  R r{};
  for (std::size_t i = 0; i < fields.size(); ++i)
    std::visit(
        [&](auto m) {
          using T = std::remove_reference_t<decltype(r.*m)>;
          if constexpr (std::is_same_v<T, bool>)
            r.*m = v[i] != 0.0;
          else
            r.*m = static_cast<T>(v[i]);
        },
        fields[i].member);
  return r;
}
template <class R>
nlohmann::ordered_json to_json(const R& r) {
  nlohmann::ordered_json j = nlohmann::ordered_json::object();
  for (const Field<R>& f : RecordFields<R>::list())
    std::visit([&](auto m) { j[f.name] = r.*m; }, f.member);
  return j;
}

struct ProtocolRecord {
  Phase phase = Phase::run;
  std::int64_t phase_start_step = 0;  // step at which the phase began
  double phase_min_time_s = 0.0;      // settle/resettle: the criterion counts after this time, s
  std::optional<SettleReport> settle;
  std::optional<SettleReport> resettle;  // a packing settled under other g or k_n
  std::optional<PackingReport> packing;
  std::optional<Energies> energy_initial;       // at the start of the main phase
  std::optional<StiffnessRamp> stiffness_ramp;  // re-settling into stiffer contacts
  std::optional<Energies> energy_start;         // at the start of the current phase's balance
  std::optional<EnergyLedger> energy_ledger;    // the engine's ledger, summed over the ranks
  std::optional<ImportReport> imported;
  std::optional<OverlapPeak> overlap_peak;  // main phase

  // Calls f(name, part) for every part, in the checkpoint's order: the one list of parts.
  template <class Self, class F>
  static void parts(Self& r, F&& f) {
    f("settle", r.settle);
    f("resettle", r.resettle);
    f("packing", r.packing);
    f("energy_initial", r.energy_initial);
    f("stiffness_ramp", r.stiffness_ramp);
    f("energy_start", r.energy_start);
    f("energy_ledger", r.energy_ledger);
    f("imported", r.imported);
    f("overlap_peak", r.overlap_peak);
  }

  // The checkpoint's /protocol: dt_s, phase_min_time_s, then the parts that are present.
  NamedArrays arrays(double dt_s) const;
  // The record of a checkpoint (its phase and /protocol); parts of another length are
  // dropped (protocol_problem() tells a restart about them).
  static ProtocolRecord from_checkpoint(const Checkpoint& c);
};

// run.json "protocol": where the sheared bed came from (never "settled" when it did not), the
// settling and packing reports, the step the shear began at.
nlohmann::ordered_json protocol_json(const ProtocolRecord& rec, const Scene& scene);

// Why a checkpoint's /protocol cannot be continued by this version ("" if it can): a part
// of another length than its field list, or no dt_s.
std::string protocol_problem(const Checkpoint& c);

}  // namespace sbdem
