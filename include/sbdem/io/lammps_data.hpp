// Reader for LAMMPS / LIGGGHTS data files of atom_style sphere ("id type diameter density
// x y z" in the Atoms section, optional "id vx vy vz wx wy wz" in Velocities), plain or
// gzip-compressed, so a packing made by either peer (or by a user) runs in sbdem as is.
// Particles get the global ids 0..N-1 in the order of the file's atom ids.
#pragma once
#include <string>

#include "sbdem/particles/particle_store.hpp"

namespace sbdem {

struct ImportedPacking {
  ParticleStore particles;     // all free, masses from diameter and density
  double density_kg_m3 = 0.0;  // the (first) density in the file
  std::int64_t atoms = 0;
};

// Throws InputError naming the file, the line and what is wrong.
ImportedPacking read_lammps_data(const std::string& path);

}  // namespace sbdem
