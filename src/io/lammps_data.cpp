// LAMMPS data files: header lines until a section keyword, then "Atoms" (sphere style) and
// optionally "Velocities". Read through zlib's gzFile, which also reads uncompressed files.
// Atoms that share an id, or whose centres are closer than half the sum of their radii
// (coincident or nearly: no packing holds them, and the run would blow up at its first step),
// are refused with their ids; pairs are found on a hash grid of cells one largest diameter
// wide (each atom against the atoms of its own and the 26 neighbouring cells).
#include "sbdem/io/lammps_data.hpp"

#include <zlib.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <sstream>
#include <unordered_map>
#include <vector>

#include "sbdem/core/error.hpp"

namespace sbdem {

namespace {

struct Atom {
  long long file_id;
  double diameter, density;
  Vec3 x, v, w;
};

class LineReader {
 public:
  explicit LineReader(const std::string& path) : path_(path), gz_(gzopen(path.c_str(), "rb")) {
    if (!gz_) throw InputError(path + ": cannot open the LAMMPS data file");
  }
  ~LineReader() { gzclose(gz_); }
  bool next(std::string& line) {
    char buf[4096];
    if (!gzgets(gz_, buf, sizeof buf)) return false;
    line = buf;
    ++number_;
    const auto hash = line.find('#');
    if (hash != std::string::npos) line.erase(hash);
    while (!line.empty() && std::isspace(static_cast<unsigned char>(line.back()))) line.pop_back();
    return true;
  }
  [[noreturn]] void fail(const std::string& what) const {
    throw InputError(path_ + ": line " + std::to_string(number_) + ": " + what);
  }

 private:
  std::string path_;
  gzFile gz_;
  long number_ = 0;
};

bool blank(const std::string& s) {
  return s.find_first_not_of(" \t") == std::string::npos;
}

void read_atoms(LineReader& in, long long n, std::vector<Atom>& atoms) {
  std::string line;
  while (static_cast<long long>(atoms.size()) < n && in.next(line)) {
    if (blank(line)) continue;
    std::istringstream s(line);
    Atom a{};
    int type = 0;
    if (!(s >> a.file_id >> type >> a.diameter >> a.density >> a.x.x >> a.x.y >> a.x.z))
      in.fail("expected 'id type diameter density x y z' (atom_style sphere)");
    if (!(a.diameter > 0.0) || !(a.density > 0.0)) in.fail("diameter and density must be positive");
    atoms.push_back(a);
  }
  if (static_cast<long long>(atoms.size()) < n) in.fail("the Atoms section ends early");
}

void read_velocities(LineReader& in, std::vector<Atom>& atoms) {
  std::vector<std::size_t> by_id(atoms.size());
  for (std::size_t k = 0; k < atoms.size(); ++k) by_id[k] = k;
  auto find = [&](long long id) {
    auto it = std::lower_bound(by_id.begin(), by_id.end(), id,
                               [&](std::size_t k, long long v) { return atoms[k].file_id < v; });
    return (it != by_id.end() && atoms[*it].file_id == id) ? *it : atoms.size();
  };
  std::string line;
  std::size_t seen = 0;
  while (seen < atoms.size() && in.next(line)) {
    if (blank(line)) continue;
    std::istringstream s(line);
    long long id;
    Vec3 v, w;
    if (!(s >> id >> v.x >> v.y >> v.z >> w.x >> w.y >> w.z))
      in.fail("expected 'id vx vy vz wx wy wz'");
    const std::size_t k = find(id);
    if (k == atoms.size()) in.fail("velocity for an unknown atom id " + std::to_string(id));
    atoms[k].v = v, atoms[k].w = w, ++seen;
  }
}

}  // namespace

// The first pair of atoms (sorted by id) sharing an id or closer than half their radii's sum.
void check_distinct_atoms(const std::string& path, const std::vector<Atom>& atoms) {
  for (std::size_t k = 1; k < atoms.size(); ++k)
    if (atoms[k].file_id == atoms[k - 1].file_id)
      throw InputError(path + ": atom id " + std::to_string(atoms[k].file_id) +
                       " appears twice in the Atoms section");
  double cell = 0.0;
  for (const Atom& a : atoms) cell = std::max(cell, a.diameter);
  if (!(cell > 0.0)) return;
  auto key = [&](const Vec3& x, int dx, int dy, int dz) {
    const auto c = [&](double v, int d) {
      return static_cast<std::int64_t>(std::floor(v / cell)) + d;
    };
    return (c(x.x, dx) * 73856093) ^ (c(x.y, dy) * 19349663) ^ (c(x.z, dz) * 83492791);
  };
  std::unordered_multimap<std::int64_t, std::size_t> grid;
  grid.reserve(atoms.size());
  for (std::size_t k = 0; k < atoms.size(); ++k) {
    const Atom& a = atoms[k];
    for (int dx = -1; dx <= 1; ++dx)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dz = -1; dz <= 1; ++dz) {
          const auto [lo, hi] = grid.equal_range(key(a.x, dx, dy, dz));
          for (auto it = lo; it != hi; ++it) {
            const Atom& b = atoms[it->second];
            const double dist = norm(a.x - b.x), reach = 0.25 * (a.diameter + b.diameter);
            if (dist >= reach) continue;
            std::ostringstream m;
            m << path << ": atoms " << b.file_id << " and " << a.file_id << " are "
              << (dist == 0.0 ? "coincident" : "nearly coincident") << " (centres " << dist
              << " m apart, their radii sum to " << 2.0 * reach
              << " m): a packing cannot hold them; remove one or move them apart";
            throw InputError(m.str());
          }
        }
    grid.emplace(key(a.x, 0, 0, 0), k);
  }
}

ImportedPacking read_lammps_data(const std::string& path) {
  LineReader in(path);
  std::string line;
  long long n = -1;
  std::vector<Atom> atoms;
  in.next(line);  // the title line
  while (in.next(line)) {
    if (blank(line)) continue;
    if (line.find(" atoms") != std::string::npos && n < 0)
      n = std::stoll(line);
    else if (line.rfind("Atoms", 0) == 0) {
      if (n < 0) in.fail("Atoms section before the 'N atoms' header line");
      read_atoms(in, n, atoms);
      std::sort(atoms.begin(), atoms.end(),
                [](const Atom& a, const Atom& b) { return a.file_id < b.file_id; });
    } else if (line.rfind("Velocities", 0) == 0) {
      read_velocities(in, atoms);
    }
  }
  if (atoms.empty())
    throw InputError(path + ": no Atoms section (or no atoms) in the LAMMPS data file");
  check_distinct_atoms(path, atoms);
  ImportedPacking out;
  out.atoms = static_cast<std::int64_t>(atoms.size());
  out.density_kg_m3 = atoms.front().density;
  for (std::size_t k = 0; k < atoms.size(); ++k) {
    const Atom& a = atoms[k];
    const double r = 0.5 * a.diameter;
    const double m = a.density * 4.0 / 3.0 * std::numbers::pi * r * r * r;
    out.particles.push_back(static_cast<std::int64_t>(k), a.x, a.v, a.w, r, m, Motion::free);
  }
  return out;
}

}  // namespace sbdem
