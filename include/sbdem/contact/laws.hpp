// The contact laws and the one place they are registered.
//
// A law is a struct of static members (HookeLaw in hooke.hpp, HertzMindlinLaw in
// hertz_mindlin.hpp show them):
//   kKind                 its ContactLawKind (the scene's material.contact_law)
//   kPairShape            whether it reads the pair's R* and m* (the passes compute them only then)
//   kRolling, kSlots      history slots per contact: the tangential spring, and with rolling
//                         (WithRolling<Law>, contact/rolling.hpp) the rolling angle; each
//                         carried by the contact history (contact/history.hpp: rotated by the
//                         wedge, moved with its owner, archived by key), projected onto the
//                         tangent plane and cut (Coulomb, the rolling limit) in the kernel
//   from_material         its parameters from the scene's material and a pair of mean particles
//                         (damping from the restitution e; k_n its equivalent linear stiffness)
//   contact_time_s        the contact time of a pair (the time step is t_c / dt_fraction)
//   evaluate<kFriction>   force and torque of a contact, on doubles or on packs (SIMD lanes)
//   stored_energy_J       the elastic energy of a contact (the energy ledger)
//   leaving_half_k_t      half the stiffness a spring leaves with (its energy counts as lost)
//   normal_stiffness      the current normal stiffness of a contact, leaving_k_n the one it
//                         leaves with (the rolling stiffness follows it)
// A law is chosen once per run: it is a template parameter of the force passes, and the engine's
// pass table has one index for it (engine/simulation.cpp); nothing is decided per contact.
// Rolling resistance composes with every law: each registered Law also has its passes
// compiled as WithRolling<Law>, taken when material.rolling_friction > 0.
// Adding a law: its file, its value of ContactLawKind with the spelling (scene/scene.hpp), its
// keys (scene/schema.cpp), and one entry in SBDEM_CONTACT_LAWS below.
#pragma once
#include "sbdem/contact/hertz_mindlin.hpp"
#include "sbdem/contact/hooke.hpp"
#include "sbdem/contact/rolling.hpp"

// X(LawType) for every law.
#define SBDEM_CONTACT_LAWS(X) X(HookeLaw) X(HertzMindlinLaw)

namespace sbdem {

// f(Law{}) for the law of kind: the one runtime choice, made outside every loop.
template <class F>
decltype(auto) visit_law(ContactLawKind kind, F&& f) {
#define SBDEM_LAW_CASE(Law) \
  if (kind == Law::kKind) return f(Law{});
  SBDEM_CONTACT_LAWS(SBDEM_LAW_CASE)
#undef SBDEM_LAW_CASE
  return f(HookeLaw{});
}

// f(Law{}) or, when rolling, f(WithRolling<Law>{}) for the law of kind.
template <class F>
decltype(auto) visit_law(ContactLawKind kind, bool rolling, F&& f) {
#define SBDEM_LAW_CASE(Law) \
  if (kind == Law::kKind) return rolling ? f(WithRolling<Law>{}) : f(Law{});
  SBDEM_CONTACT_LAWS(SBDEM_LAW_CASE)
#undef SBDEM_LAW_CASE
  return f(HookeLaw{});
}
inline bool has_rolling(const ContactParams& c) {
  return c.rolling.on();
}

// The law's kernel on a contact's history slots (theta: the rolling angle, unused without).
template <class Law, bool kFriction, class R>
ContactResultOf<R> evaluate_law(const ContactParams& p, const ContactKinematicsOf<R>& c,
                                double dt_s, Vec3Of<R>& spring, Vec3Of<R>& theta) {
  if constexpr (Law::kRolling) {
    return Law::template evaluate<kFriction>(p, c, dt_s, spring, theta);
  } else {
    (void)theta;
    return Law::template evaluate<kFriction>(p, c, dt_s, spring);
  }
}

}  // namespace sbdem
