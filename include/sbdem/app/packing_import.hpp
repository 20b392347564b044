// LAMMPS / LIGGGHTS data files as the particles of a scene (io/lammps_data.cpp reads them):
//   kind "particles", [particles] file: the file's atoms become particles.list (free, with
//     the file's velocities), between the scene's [[walls]] (planes, cylinders);
//   kind "split_bottom", [preparation] packing: the file's atoms replace the fill; the run
//     then settles, glues and shears them like a fill.
// A settled packing overlaps a little, so overlaps between its particles are accepted; a
// particle behind a wall (or outside the cell), a wall overlap above the overlap guard's
// stop limit, another density than material.density, or radii outside the scene's range are
// bad input naming the key, the atom and the reason.
#pragma once
#include <string>

#include "sbdem/io/lammps_data.hpp"
#include "sbdem/model/derived.hpp"
#include "sbdem/scene/scene.hpp"

namespace sbdem {

// Whether the file starts with the HDF5 signature (a prepared.h5); else it is read as a
// LAMMPS data file.
bool is_hdf5_file(const std::string& path);

// particles.file into scene.particles.list (and radius_mean, unless the scene sets it).
void load_particle_file(Scene& scene);

// split_bottom: the packing must fit the cell and the scene's particles (see above).
void check_packing_fits_cell(const Scene& scene, const DerivedParameters& d,
                             const ImportedPacking& packing);

}  // namespace sbdem
