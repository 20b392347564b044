// The stiffness ramp (see the header).
#include "sbdem/model/stiffness_ramp.hpp"

#include <algorithm>
#include <cmath>

namespace sbdem {

ContactParams ramped_contact(const ContactParams& target, double k_old_N_m, double f) {
  if (f >= 1.0) return target;
  const double s = k_old_N_m * std::pow(target.k_n / k_old_N_m, std::max(f, 0.0)) / target.k_n;
  ContactParams c = target;
  c.k_n *= s, c.k_t *= s;
  c.eta_n *= std::sqrt(s), c.eta_t *= std::sqrt(s);
  c.hertz.e_star_Pa *= s, c.hertz.g_star_Pa *= s;  // Hertz-Mindlin: its stiffnesses scale so
  return c;
}

StiffnessRamp StiffnessRamp::into(const ContactParams& target, double t_c_s, double k_old_N_m,
                                  double now_s) {
  // t_c of the old stiffness is t_c sqrt(k_new / k_old).
  return {k_old_N_m, now_s, kContactTimes * t_c_s * std::sqrt(target.k_n / k_old_N_m)};
}

}  // namespace sbdem
