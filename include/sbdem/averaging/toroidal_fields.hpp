// From the raw per-bin sums of the toroidal averager to the fields of SPEC section 4.
//
// Raw sums per bin (SBDEM_TOROIDAL_SUMS: kSum* offsets, kSumFields doubles per bin),
// accumulated over samples; vectors and tensors in the local cylindrical basis (r, theta, z),
// tensors row-major 3x3. Particle quantities are each free particle's shares of the bin (see
// toroidal.hpp):
//   count, solid volume, mass, momentum m v (3), m v v (9), m v_theta / r, contacts,
//   fabric V_p n n (9); contact stress -l F (9) of the branch pieces in the bin;
//   mean flow: sum over samples of (sum m v)(sum m v)/(sum m) of the bin (9, from the sums
//   over all ranks), so the kinetic stress is sum m v v - mean flow: the fluctuations about
//   each sample's bin mean;
//   material: sum over samples of the bin's fraction open to free particles and below the
//   free surface; below surface: the same without the walls; bulk: the material at least a
//   margin (one mean diameter) from the glued walls and the surface (material_volume.hpp).
//
// Derivation (derive_fields): densities divide by the material volume, V x (sum of material
// fractions); the mean velocity is momentum / mass, the angular velocity the mass-weighted
// mean of v_theta / r; the strain rate comes from gradients of the mean velocity on the grid
// (d/dtheta = 0): central differences between valid neighbours, one-sided where only one
// neighbour is valid; the scalar invariants use Eigen's SelfAdjointEigenSolver on the
// symmetric part of a tensor. A bin is valid when it had at least one sample, its mean bulk
// fraction is at least min_bulk_fraction (then it is material, its centre, where the
// gradients and the grid put the value, lies in it, and it is out of the layered zone next to
// the walls and the surface), its mean particle count at least min_particles and its
// pressure positive and, under gravity, at least kMinWeightShare of the weight per area of
// the free material above the bin's centre in its column: then every field of the bin means
// what its name says. Every field but
// the four volume fractions is 0 in an invalid bin (never NaN), and ratios with a zero
// denominator (1/gammadot of an unsheared bin, a shape factor of an isotropic tensor) are 0.
#pragma once
#include <cstdint>
#include <iterator>
#include <string_view>
#include <vector>

#include "sbdem/averaging/toroidal_grid.hpp"

namespace sbdem {

// X(Id, name, components, unit, what): one bin's raw sums in the order of its record. The
// offsets kSum<Id> follow from the components (a new sum goes here, nowhere else); the name
// is the sum's dataset in a checkpoint (averaging_sum_<name>).
#define SBDEM_TOROIDAL_SUMS(X)                                                               \
  X(Count, "count", 1, "1", "particles (samples x particle shares)")                         \
  X(Volume, "volume", 1, "m^3", "solid volume")                                              \
  X(Mass, "mass", 1, "kg", "mass")                                                           \
  X(Momentum, "momentum", 3, "kg m/s", "momentum m v")                                       \
  X(Mvv, "mvv", 9, "kg m^2/s^2", "m v v")                                                    \
  X(Contact, "contact", 9, "N m", "contact stress moment -sum l F")                          \
  X(Fabric, "fabric", 9, "m^3", "fabric sum V_p n n")                                        \
  X(Contacts, "contacts", 1, "1", "contacts (samples x contacts x shares)")                  \
  X(Omega, "omega", 1, "kg rad/s", "sum m v_theta / r")                                      \
  X(MeanFlow, "mean_flow", 9, "kg m^2/s^2", "mean flow (sum m v)(sum m v)/(sum m) (rank 0)") \
  X(Material, "material", 1, "1", "samples x material fraction (rank 0)")                    \
  X(Below, "below", 1, "1", "samples x fraction below the surface (rank 0)")                 \
  X(Bulk, "bulk", 1, "1", "samples x bulk fraction (rank 0)")

struct RawSum {
  const char* name;  // dataset name in a checkpoint (averaging_sum_NAME)
  int components;    // doubles per bin
  const char* unit;
  const char* what;
};
inline constexpr RawSum kRawSums[] = {
#define SBDEM_RAW_SUM_ENTRY(id, name, n, unit, what) RawSum{name, n, unit, what},
    SBDEM_TOROIDAL_SUMS(SBDEM_RAW_SUM_ENTRY)
#undef SBDEM_RAW_SUM_ENTRY
};
inline constexpr int kRawSumCount = static_cast<int>(std::size(kRawSums));

// The offset of sum `index` (of kRawSums) in a bin's record: the components before it.
constexpr int raw_sum_offset(int index) {
  int offset = 0;
  for (int i = 0; i < index; ++i) offset += kRawSums[i].components;
  return offset;
}
enum RawSumIndex : int {
#define SBDEM_RAW_SUM_INDEX(id, name, n, unit, what) kRawSumIndex##id,
  SBDEM_TOROIDAL_SUMS(SBDEM_RAW_SUM_INDEX)
#undef SBDEM_RAW_SUM_INDEX
};
// Offsets into one bin's raw sums: kSumCount, kSumVolume, ..., and the record's length.
#define SBDEM_RAW_SUM_OFFSET(id, name, n, unit, what) \
  inline constexpr int kSum##id = raw_sum_offset(kRawSumIndex##id);
SBDEM_TOROIDAL_SUMS(SBDEM_RAW_SUM_OFFSET)
#undef SBDEM_RAW_SUM_OFFSET
inline constexpr int kSumFields = raw_sum_offset(kRawSumCount);
inline constexpr int kSampleFields = 4;  // per sample and bin, reduced: mass, momentum (3)
// Surface profile, per radial surface bin: mass and sum m v_theta / r of the surface layer.
inline constexpr int kSurfaceMass = 0, kSurfaceOmega = 1, kSurfaceFields = 2;

// Material constants of the derived numbers.
struct FieldConstants {
  double diameter_m;            // d, mean particle diameter
  double density_kg_m3;         // rho, particle material density (I, T_p)
  double stiffness_N_m;         // k_n (p*)
  double min_particles;         // valid bins: mean particle count at least this
  double min_bulk_fraction;     // valid bins: mean bulk fraction at least this
  double gravity_z_m_s2 = 0.0;  // g along -z: valid bins carry a tenth of the weight above
};

// A valid bin's pressure is at least this share of the weight per area of the free material
// above its centre (a settled or flowing bed carries its weight: sigma_zz equals it up to the
// walls' share; a bed that never settled, particles floating without a contact network, does
// not, and its mu = tau/p is noise over noise).
inline constexpr double kMinWeightShare = 0.1;

// X(name, components, unit, description): every field of fields.h5 except valid.
#define SBDEM_TOROIDAL_FIELDS(X)                                                                   \
  X(nu, 1, "1",                                                                                    \
    "volume fraction: solid volume of the free particles in the bin (each sphere shared by the "   \
    "part inside the bin) / material volume of the bin (material_fraction x bin volume)")          \
  X(density, 1, "kg/m^3", "mass density: free particles' mass in the bin / material volume")       \
  X(n_particles, 1, "1", "mean number of free particles in the bin per sample (shares)")           \
  X(coordination, 1, "1",                                                                          \
    "contacts per free particle (particle, glued-particle and wall contacts)")                     \
  X(velocity, 3, "m/s", "mass-weighted mean velocity (v_r, v_theta, v_z)")                         \
  X(angular_velocity, 1, "rad/s", "mass-weighted mean of each particle's v_theta / r")             \
  X(stress_kinetic, 9, "Pa", "kinetic stress sum m v' v' / V, v' about the sample's bin mean")     \
  X(stress_contact, 9, "Pa",                                                                       \
    "contact stress -sum l F / V, each branch vector shared among the bins it crosses, "           \
    "compression positive")                                                                        \
  X(stress, 9, "Pa", "total stress sigma = stress_kinetic + stress_contact")                       \
  X(fabric, 9, "1", "fabric sum V_p sum_c n_c n_c / V (V_p the particle's volume in the bin)")     \
  X(strain_rate, 9, "1/s", "strain-rate tensor from gradients of the mean velocity, d/dtheta = 0") \
  X(p, 1, "Pa", "pressure tr(sigma)/3")                                                            \
  X(p_kinetic, 1, "Pa", "kinetic pressure tr(stress_kinetic)/3")                                   \
  X(tau, 1, "Pa", "shear stress sigma_dev")                                                        \
  X(mu, 1, "1", "macroscopic friction tau / p")                                                    \
  X(gammadot, 1, "1/s", "shear rate e_dev of the strain-rate tensor")                              \
  X(I, 1, "1", "inertial number gammadot d / sqrt(p / rho)")                                       \
  X(I_k, 1, "1", "inertial number with the kinetic pressure: gammadot d / sqrt(p_kinetic / rho)")  \
  X(p_star, 1, "1", "local compressibility p d / k_n")                                             \
  X(F_v, 1, "1", "isotropic fabric tr(F)/3")                                                       \
  X(F_dev, 1, "1", "deviatoric fabric F_dev")                                                      \
  X(contact_number_density, 1, "1", "contact number density 3 F_v")                                \
  X(stress_shape, 1, "1", "stress deviator shape factor sigma2 / sigma1")                          \
  X(fabric_shape, 1, "1", "fabric deviator shape factor F2 / F1")                                  \
  X(T_gammadot, 1, "s", "shear time scale 1 / gammadot (0 where gammadot = 0)")                    \
  X(T_p, 1, "s", "pressure time scale d sqrt(rho / p)")                                            \
  X(material_fraction, 1, "1",                                                                     \
    "mean fraction of the bin open to free particles and below the free surface (the "             \
    "normaliser of the densities); kept in invalid bins")                                          \
  X(open_fraction, 1, "1",                                                                         \
    "fraction of the bin beyond the glued shells (open to free particles); kept in invalid bins")  \
  X(below_surface_fraction, 1, "1",                                                                \
    "mean fraction of the bin below the free surface (top of the free spheres); kept in invalid "  \
    "bins")                                                                                        \
  X(bulk_fraction, 1, "1",                                                                         \
    "mean fraction of the bin that is material at least wall_margin_m from the glued walls and "   \
    "the free surface (out of their layered zone); valid needs min_bulk_fraction of it; kept in "  \
    "invalid bins")

// The four volume fractions describe the bin, not its material: kept where the bin is invalid.
inline bool kept_in_invalid_bins(const char* name) {
  const std::string_view n(name);
  return n == "material_fraction" || n == "open_fraction" || n == "below_surface_fraction" ||
         n == "bulk_fraction";
}

struct FieldValues {
#define SBDEM_DECLARE_TOROIDAL_FIELD(name, ncomp, unit, doc) std::vector<double> name;
  SBDEM_TOROIDAL_FIELDS(SBDEM_DECLARE_TOROIDAL_FIELD)
#undef SBDEM_DECLARE_TOROIDAL_FIELD
  std::vector<std::uint8_t> valid;  // per bin
};

// Volumetric mean Q_v = tr Q / 3 and, of the deviator's sorted eigenvalues Q1 >= Q2 >= Q3,
// Q_dev = sqrt(((Q1-Q2)^2 + (Q2-Q3)^2 + (Q3-Q1)^2)/6) and the shape factor Q2/Q1 (0 if Q1 = 0),
// of the symmetric part of the row-major 3x3 tensor q.
struct TensorInvariants {
  double mean, dev, shape;
};
TensorInvariants tensor_invariants(const double* q);

// Every field's values in list order (fields.h5's order), one after the other, into out.
void flatten_fields(const FieldValues& f, std::vector<double>& out);

// Fields from raw sums (n_bins x kSumFields) over n_samples samples; open_fraction per bin.
FieldValues derive_fields(const ToroidalGrid& grid, const FieldConstants& c, const double* sums,
                          const std::vector<double>& open_fraction, double n_samples);

}  // namespace sbdem
