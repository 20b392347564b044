// The XDMF sidecar of particles.h5 (see xdmf.cpp for its form).
#pragma once
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace sbdem::h5md_io {

// The XDMF document of the file h5_name (a name beside it) holding N particles and the
// snapshots of history ((step, time s) of each).
std::string xdmf_document(const std::string& h5_name, std::int64_t n,
                          const std::vector<std::pair<std::int64_t, double>>& history);

}  // namespace sbdem::h5md_io
