// The rules between the keys of one section (private to src/scene/; the schema table names
// them, the reader runs them once the section's keys are read): a rule that ties keys
// together, a member derived from what the file gave. In src/scene/checks.cpp.
#pragma once
#include "sbdem/scene/schema.hpp"

namespace sbdem {

void check_material(Scene& s, const SectionCheck& c);   // k_t > 0 when friction > 0
void check_time(Scene& s, const SectionCheck& c);       // spin-up within the rotation
void check_geometry(Scene& s, const SectionCheck& c);   // 0 < r_inner < r_split < r_outer
void check_particles(Scene& s, const SectionCheck& c);  // radius_mean_given
void check_wall(Scene& s, const SectionCheck& c);       // a plane's unit normal
void check_averaging(Scene& s, const SectionCheck& c);  // enabled by the section

}  // namespace sbdem
