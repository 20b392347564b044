// The stiffness ramp: a packing settled with softer contacts (k_old) continued with stiffer
// ones would store k_new / k_old times the energy in its overlaps and throw the bed up, so k_n
// rises geometrically from k_old to the scene's over kContactTimes contact times of the old
// stiffness while the bed re-settles (the overlaps relax as the contacts stiffen); k_t rises
// with k_n and the dashpots as sqrt(k), which keeps the restitution.
#pragma once

#include "sbdem/contact/contact_params.hpp"

namespace sbdem {

// The contact law a fraction f in [0, 1] through a ramp from k_old to target.k_n (target
// exactly at f >= 1).
ContactParams ramped_contact(const ContactParams& target, double k_old_N_m, double f);

struct StiffnessRamp {
  static constexpr double kContactTimes = 50.0;  // length, in contact times of k_old

  double k_old_N_m = 0.0;   // N/m, the stiffness the packing was settled with
  double start_s = 0.0;     // s, simulated time the ramp starts at
  double duration_s = 0.0;  // s

  // The ramp from k_old to the contact law whose mean-pair contact time is t_c_s, from now.
  static StiffnessRamp into(const ContactParams& target, double t_c_s, double k_old_N_m,
                            double now_s);
  double fraction(double t_s) const { return (t_s - start_s) / duration_s; }
  bool active(double t_s) const { return t_s < start_s + duration_s; }
  ContactParams contact_at(const ContactParams& target, double t_s) const {
    return ramped_contact(target, k_old_N_m, fraction(t_s));
  }
};

}  // namespace sbdem
