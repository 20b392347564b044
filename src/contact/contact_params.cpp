// Closed forms of the damped linear oscillator that links (k_n, e) to (eta_n, t_c).
#include "sbdem/contact/contact_params.hpp"

#include <cmath>
#include <limits>
#include <numbers>

namespace sbdem {

double damping_from_restitution(double k_n, double e, double reduced_mass_kg) {
  const double ln_e = std::log(e);
  const double pi = std::numbers::pi;
  return -2.0 * ln_e * std::sqrt(reduced_mass_kg * k_n / (pi * pi + ln_e * ln_e));
}

double contact_time(double k_n, double eta_n, double reduced_mass_kg) {
  const double half_rate = eta_n / (2.0 * reduced_mass_kg);
  const double omega2 = k_n / reduced_mass_kg - half_rate * half_rate;
  if (!(omega2 > 0.0)) return std::numeric_limits<double>::quiet_NaN();
  return std::numbers::pi / std::sqrt(omega2);
}

double restitution_of(double k_n, double eta_n, double reduced_mass_kg) {
  return std::exp(-eta_n * contact_time(k_n, eta_n, reduced_mass_kg) / (2.0 * reduced_mass_kg));
}

}  // namespace sbdem
