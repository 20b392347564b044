// The protocol record's checkpoint arrays (see the header).
#include "sbdem/protocol/record.hpp"

namespace sbdem {

NamedArrays ProtocolRecord::arrays(double dt_s) const {
  NamedArrays a{{"dt_s", {dt_s}}, {"phase_min_time_s", {phase_min_time_s}}};
  parts(*this, [&](const char* name, const auto& part) {
    if (part) a.emplace_back(name, to_values(*part));
  });
  return a;
}

ProtocolRecord ProtocolRecord::from_checkpoint(const Checkpoint& c) {
  ProtocolRecord r;
  r.phase = phase_from_name(c.info.phase).value_or(Phase::run);
  r.phase_start_step = c.info.phase_start_step;
  const std::vector<double>* t = find_array(c.protocol, "phase_min_time_s");
  r.phase_min_time_s = t != nullptr && !t->empty() ? (*t)[0] : 0.0;
  parts(r, [&](const char* name, auto& part) {
    using Part = typename std::remove_reference_t<decltype(part)>::value_type;
    if (const std::vector<double>* v = find_array(c.protocol, name)) part = from_values<Part>(*v);
  });
  return r;
}

namespace {

// Where the sheared bed came from, and whether it settled (never "settled" when it did not).
std::string packing_source(const ProtocolRecord& rec, const Scene& scene) {
  const bool settled = rec.settle && rec.settle->settled;
  const bool resettled = !rec.resettle || rec.resettle->settled;
  const std::string not_settled =
      std::string(" (not settled") + (scene.preparation.allow_unsettled
                                          ? ": sheared as it was, preparation.allow_unsettled)"
                                          : ")");
  const std::string& packing = scene.preparation.packing;
  if (packing.empty())
    return settled ? "filled and settled in this run" : "filled in this run" + not_settled;
  if (rec.imported)
    return packing + " (LAMMPS data file, " +
           (settled ? "settled in this run)" : "not settled in this run)");
  std::string s = packing + (settled ? "" : " (its bed was not settled when it was prepared)");
  return resettled ? s : s + " (re-settled in this run, not settled)";
}

nlohmann::ordered_json settle_json(const SettleReport& r) {
  nlohmann::ordered_json j = to_json(r);  // the criterion goes before "settled", as before
  j.erase("settled");
  j["criterion"] =
      "mean KE per particle < settle_ke_fraction * E, E = m g d (m (d/t_c)^2 at g = 0)";
  j["settled"] = r.settled;
  return j;
}

}  // namespace

nlohmann::ordered_json protocol_json(const ProtocolRecord& rec, const Scene& scene) {
  nlohmann::ordered_json p = {{"packing_source", packing_source(rec, scene)}};
  if (rec.settle) p["settle"] = settle_json(*rec.settle);
  if (rec.packing) p["packing"] = to_json(*rec.packing);
  if (rec.resettle) {
    nlohmann::ordered_json r = settle_json(*rec.resettle);
    r["reason"] = "the packing was settled with another gravity or material.stiffness";
    p["resettle"] = std::move(r);
  }
  p["shear_start_step"] = rec.phase_start_step;
  return p;
}

std::string protocol_problem(const Checkpoint& c) {
  const std::vector<double>* dt = find_array(c.protocol, "dt_s");
  if (dt == nullptr || dt->size() != 1) return "its /protocol has no time step (dt_s)";
  std::string problem;
  ProtocolRecord r;
  ProtocolRecord::parts(r, [&](const char* name, auto& part) {
    using Part = typename std::remove_reference_t<decltype(part)>::value_type;
    const std::vector<double>* v = find_array(c.protocol, name);
    const std::size_t n = RecordFields<Part>::list().size();
    if (v != nullptr && v->size() != n && problem.empty())
      problem = "its /protocol/" + std::string(name) + " holds " + std::to_string(v->size()) +
                " numbers, this sbdem reads " + std::to_string(n);
  });
  return problem;
}

}  // namespace sbdem
