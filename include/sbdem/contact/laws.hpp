// The contact laws and the one place they are registered.
//
// A law is a struct of static members (HookeLaw in hooke.hpp, HertzMindlinLaw in
// hertz_mindlin.hpp show them):
//   kKind                 its ContactLawKind (the scene's material.contact_law)
//   kPairShape            whether it reads the pair's R* and m* (the passes compute them only then)
//   kSlots                history slots per contact; today one, the tangential spring: carried
//                         by the contact history (contact/history.hpp: rotated by the wedge,
//                         moved with its owner, archived by key), projected onto the tangent
//                         plane and cut by Coulomb in the kernel (add_tangential)
//   from_material         its parameters from the scene's material and a pair of mean particles
//                         (damping from the restitution e; k_n its equivalent linear stiffness)
//   contact_time_s        the contact time of a pair (the time step is t_c / dt_fraction)
//   evaluate<kFriction>   force and torque of a contact, on doubles or on packs (SIMD lanes)
//   stored_energy_J       the elastic energy of a contact (the energy ledger)
//   leaving_half_k_t      half the stiffness a spring leaves with (its energy counts as lost)
// A law is chosen once per run: it is a template parameter of the force passes, and the engine's
// pass table has one index for it (engine/simulation.cpp); nothing is decided per contact.
// Adding a law: its file, its value of ContactLawKind with the spelling (scene/scene.hpp), its
// keys (scene/schema.cpp), and one entry in SBDEM_CONTACT_LAWS below.
#pragma once
#include "sbdem/contact/hertz_mindlin.hpp"
#include "sbdem/contact/hooke.hpp"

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

}  // namespace sbdem
