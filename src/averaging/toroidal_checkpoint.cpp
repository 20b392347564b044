// The toroidal averager's checkpoint: named arrays of the checkpoint's /extra group (one
// dataset each, written and read by io/checkpoint through the io/h5 layer), so every quantity
// is found by its name:
//   averaging_format (kFormat) and one number per entry of SBDEM_AVERAGER_STATE (grid,
//   binning, material-volume settings, block length, samples, window times);
//   averaging_sum_NAME per raw sum of SBDEM_TOROIDAL_SUMS (toroidal_fields.hpp), blocks x
//   bins x components; averaging_surface_NAME per surface sum, blocks x surface bins;
//   averaging_block_counts and averaging_wall_envelopes; averaging_error_subsectors (K) and,
//   when K > 0, averaging_subsector_NAME per raw sum, sub-sectors x bins x components (the
//   spatial error's sums over the whole window, subsectors.hpp).
// A checkpoint of the positional format 3 (averaging_state read by index, averaging_block_sums
// with the 47 sums of kFormat3Sums per bin) is first translated into these names, so one
// reader serves both. A raw sum the checkpoint lacks (added to the table since) refuses the
// checkpoint's samples naming the sum; without samples the averages start afresh. A checkpoint
// without averaging_error_subsectors (older than the spatial error) continues its samples
// without sub-sectors: the window's fields state the time error alone (error_subsectors = 0).
#include <algorithm>
#include <iterator>
#include <stdexcept>
#include <string>

#include "sbdem/averaging/toroidal.hpp"

namespace sbdem {

namespace {

using Arrays = ToroidalAverager::Arrays;

constexpr double kFormat = 4.0;   // named arrays
constexpr double kFormat3 = 3.0;  // positional: averaging_state, averaging_block_sums
const std::string kPrefix = "averaging_";
const std::string kFormatName = kPrefix + "format";
const std::string kCountsName = kPrefix + "block_counts";
const std::string kEnvelopesName = kPrefix + "wall_envelopes";
const std::string kOldStateName = kPrefix + "state";  // formats 1 to 3
const std::string kOldBlocksName = kPrefix + "block_sums";

// X(name, what): the averager's state, one number each (averaging_NAME), in the order of
// format 3's state vector (its entries 1 to 14; entry 0 was the format).
#define SBDEM_AVERAGER_STATE(X)                          \
  X(nr, "radial bins")                                   \
  X(nz, "vertical bins")                                 \
  X(r_min_m, "m, inner radius of the grid")              \
  X(r_max_m, "m, outer radius of the grid")              \
  X(z_max_m, "m, top of the grid")                       \
  X(wedge_rad, "rad, sector of the grid")                \
  X(binning, "Binning as a number")                      \
  X(ray_spacing_m, "m, material-volume rays")            \
  X(block_length, "samples per complete block")          \
  X(samples, "samples taken")                            \
  X(t_first_s, "s, simulated time of the first sample")  \
  X(t_last_s, "s, simulated time of the last sample")    \
  X(probe_radius_m, "m, ball that finds the open space") \
  X(wall_margin_m, "m, layered zone next to the walls and surface")

struct State {
#define SBDEM_STATE_MEMBER(name, what) double name = 0.0;
  SBDEM_AVERAGER_STATE(SBDEM_STATE_MEMBER)
#undef SBDEM_STATE_MEMBER
};

// The surface profile's sums (per surface bin).
struct SurfaceSum {
  const char* name;
  int offset;
};
constexpr SurfaceSum kSurfaceSums[] = {{"mass", kSurfaceMass}, {"omega", kSurfaceOmega}};
static_assert(static_cast<int>(std::size(kSurfaceSums)) == kSurfaceFields,
              "name every surface sum");

// Format 3's raw sums in their order in its records (the sums of that sbdem): what its
// averaging_block_sums holds, whatever SBDEM_TOROIDAL_SUMS has become since.
struct Format3Sum {
  const char* name;
  int components;
};
constexpr Format3Sum kFormat3Sums[] = {
    {"count", 1},    {"volume", 1}, {"mass", 1},     {"momentum", 3}, {"mvv", 9},
    {"contact", 9},  {"fabric", 9}, {"contacts", 1}, {"omega", 1},    {"mean_flow", 9},
    {"material", 1}, {"below", 1},  {"bulk", 1}};
constexpr int format3_sum_fields() {
  int n = 0;
  for (const Format3Sum& f : kFormat3Sums) n += f.components;
  return n;
}
constexpr std::size_t kFormat3SumFields = format3_sum_fields();
static_assert(kFormat3SumFields == 47, "format 3 kept 47 sums per bin");

const std::vector<double>* find(const Arrays& arrays, const std::string& name) {
  for (const auto& [n, v] : arrays)
    if (n == name) return &v;
  return nullptr;
}

const std::vector<double>& need(const Arrays& arrays, const std::string& name) {
  if (const std::vector<double>* v = find(arrays, name)) return *v;
  throw std::runtime_error("checkpoint: the toroidal averages have no array " + name +
                           " (written by an older sbdem, whose averages cannot be continued)");
}

double number(const Arrays& arrays, const std::string& name) {
  const std::vector<double>& v = need(arrays, name);
  if (v.size() != 1)
    throw std::runtime_error("checkpoint: the toroidal averages' " + name + " holds " +
                             std::to_string(v.size()) + " numbers, not one");
  return v[0];
}

State read_state(const Arrays& arrays) {
  State s;
#define SBDEM_STATE_READ(name, what) s.name = number(arrays, kPrefix + #name);
  SBDEM_AVERAGER_STATE(SBDEM_STATE_READ)
#undef SBDEM_STATE_READ
  return s;
}

void add_state(Arrays& out, const State& s) {
#define SBDEM_STATE_WRITE(name, what) out.push_back({kPrefix + #name, {s.name}});
  SBDEM_AVERAGER_STATE(SBDEM_STATE_WRITE)
#undef SBDEM_STATE_WRITE
}

std::string sum_name(const char* name) {
  return kPrefix + "sum_" + name;
}
std::string surface_name(const char* name) {
  return kPrefix + "surface_" + name;
}
std::string subsector_name(const char* name) {
  return kPrefix + "subsector_" + name;
}
const std::string kSubsectorsName = kPrefix + "error_subsectors";

// Sums of n_blocks blocks of `record` doubles per item (n_items items from `first` in each
// block) as one array per field group: `components` doubles at `offset` of each item.
std::vector<double> split_column(const std::vector<double>& blocks, std::size_t block_size,
                                 std::size_t first, std::size_t n_items, std::size_t record,
                                 std::size_t offset, std::size_t components) {
  const std::size_t n_blocks = block_size == 0 ? 0 : blocks.size() / block_size;
  std::vector<double> out;
  out.reserve(n_blocks * n_items * components);
  for (std::size_t j = 0; j < n_blocks; ++j)
    for (std::size_t i = 0; i < n_items; ++i) {
      const double* at = blocks.data() + j * block_size + first + i * record + offset;
      out.insert(out.end(), at, at + components);
    }
  return out;
}

// The samples of a state array of formats 1 to 3 (format 1: index 8, later: index 10).
double samples_in(const std::vector<double>& state) {
  const std::size_t at = state.empty() || state[0] == 1.0 ? 8 : 10;
  return state.size() > at ? state[at] : -1.0;
}

// The arrays of a positional checkpoint (formats 1 to 3) under the names of kFormat. Of
// formats 1 and 2 only the format, the samples and the grid's top (which a restart without
// samples adopts).
Arrays from_positional(const Arrays& arrays) {
  const std::vector<double>& state = need(arrays, kOldStateName);
  constexpr std::size_t kFormat3StateSize = 15;
  Arrays out;
  if (state.size() != kFormat3StateSize || state[0] != kFormat3) {
    out.push_back({kFormatName, {state.empty() ? 0.0 : state[0]}});
    out.push_back({kPrefix + "samples", {samples_in(state)}});
    if (state.size() > 5) out.push_back({kPrefix + "z_max_m", {state[5]}});
    return out;
  }
  out.push_back({kFormatName, {kFormat}});
  State s;
  std::size_t e = 1;
#define SBDEM_STATE_AT(name, what) s.name = state[e++];
  SBDEM_AVERAGER_STATE(SBDEM_STATE_AT)
#undef SBDEM_STATE_AT
  add_state(out, s);
  const std::vector<double>& blocks = need(arrays, kOldBlocksName);
  const std::vector<double>& counts = need(arrays, kCountsName);
  const auto nb = static_cast<std::size_t>(s.nr * s.nz);
  const auto ns = static_cast<std::size_t>(s.nr) * kSurfaceBinsPerBin;
  const std::size_t bs = nb * kFormat3SumFields + ns * kSurfaceFields;
  if (blocks.size() != counts.size() * bs)
    throw std::runtime_error(
        "checkpoint: the toroidal average arrays do not match their sample count");
  std::size_t offset = 0;
  for (const Format3Sum& f : kFormat3Sums) {
    out.push_back({sum_name(f.name),
                   split_column(blocks, bs, 0, nb, kFormat3SumFields, offset, f.components)});
    offset += f.components;
  }
  for (const SurfaceSum& f : kSurfaceSums)
    out.push_back(
        {surface_name(f.name), split_column(blocks, bs, nb * kFormat3SumFields, ns, kSurfaceFields,
                                            static_cast<std::size_t>(f.offset), 1)});
  out.push_back({kCountsName, counts});
  out.push_back({kEnvelopesName, need(arrays, kEnvelopesName)});
  return out;
}

// Copies `column` (n_blocks x n_items x components) into the blocks at `offset` of each item.
void merge_column(std::vector<double>& blocks, std::size_t block_size, std::size_t first,
                  std::size_t n_items, std::size_t record, std::size_t offset,
                  std::size_t components, const std::vector<double>& column) {
  const std::size_t n_blocks = block_size == 0 ? 0 : blocks.size() / block_size;
  if (column.size() != n_blocks * n_items * components)
    throw std::runtime_error(
        "checkpoint: the toroidal average arrays do not match their sample count");
  const double* from = column.data();
  for (std::size_t j = 0; j < n_blocks; ++j)
    for (std::size_t i = 0; i < n_items; ++i, from += components)
      std::copy(from, from + components,
                blocks.data() + j * block_size + first + i * record + offset);
}

}  // namespace

std::int64_t samples_averaged(const ToroidalAverager::Arrays& extra) {
  const std::vector<double>* samples = find(extra, kPrefix + "samples");
  if (samples == nullptr && find(extra, kOldStateName) != nullptr)
    return static_cast<std::int64_t>(std::max(0.0, samples_in(*find(extra, kOldStateName))));
  return samples != nullptr && samples->size() == 1
             ? static_cast<std::int64_t>(std::max(0.0, (*samples)[0]))
             : 0;
}

ToroidalAverager::Arrays ToroidalAverager::checkpoint_arrays(MPI_Comm comm) const {
  std::vector<double> global(blocks_.size());
  MPI_Allreduce(blocks_.data(), global.data(), static_cast<int>(blocks_.size()), MPI_DOUBLE,
                MPI_SUM, comm);
  State s;
  s.nr = grid_.nr, s.nz = grid_.nz, s.r_min_m = grid_.r_min_m, s.r_max_m = grid_.r_max_m;
  s.z_max_m = grid_.z_max_m, s.wedge_rad = grid_.wedge_rad;
  s.binning = static_cast<double>(cfg_.binning), s.ray_spacing_m = cfg_.ray_spacing_m;
  s.block_length = static_cast<double>(block_length_);
  s.samples = static_cast<double>(n_samples_), s.t_first_s = t_first_s_, s.t_last_s = t_last_s_;
  s.probe_radius_m = cfg_.probe_radius_m, s.wall_margin_m = cfg_.wall_margin_m;
  Arrays out{{kFormatName, {kFormat}}};
  add_state(out, s);
  const auto nb = static_cast<std::size_t>(grid_.n_bins());
  const auto ns = static_cast<std::size_t>(n_surface_);
  const std::size_t bs = block_size();
  for (int k = 0; k < kRawSumCount; ++k)
    out.push_back(
        {sum_name(kRawSums[k].name),
         split_column(global, bs, 0, nb, kSumFields, static_cast<std::size_t>(raw_sum_offset(k)),
                      static_cast<std::size_t>(kRawSums[k].components))});
  for (const SurfaceSum& f : kSurfaceSums)
    out.push_back(
        {surface_name(f.name), split_column(global, bs, nb * kSumFields, ns, kSurfaceFields,
                                            static_cast<std::size_t>(f.offset), 1)});
  out.push_back({kCountsName, block_counts_});
  out.push_back({kEnvelopesName, material_->wall_envelopes()});
  out.push_back({kSubsectorsName, {static_cast<double>(n_sectors_)}});
  if (n_sectors_ == 0) return out;
  std::vector<double> sectors(sectors_.size());
  MPI_Allreduce(sectors_.data(), sectors.data(), static_cast<int>(sectors_.size()), MPI_DOUBLE,
                MPI_SUM, comm);
  for (int k = 0; k < kRawSumCount; ++k)
    out.push_back({subsector_name(kRawSums[k].name),
                   split_column(sectors, nb * kSumFields, 0, nb, kSumFields,
                                static_cast<std::size_t>(raw_sum_offset(k)),
                                static_cast<std::size_t>(kRawSums[k].components))});
  return out;
}

// The sub-sector sums of a checkpoint with samples (its K, 0 when it has none), on rank 0;
// without samples the scene's K and zero sums.
void ToroidalAverager::restore_subsectors(const Arrays& arrays, double samples, int rank) {
  if (samples > 0.0) {
    const std::vector<double>* k = find(arrays, kSubsectorsName);
    n_sectors_ = k != nullptr && k->size() == 1 ? static_cast<int>((*k)[0]) : 0;
  }
  const auto nb = static_cast<std::size_t>(grid_.n_bins());
  sectors_.assign(static_cast<std::size_t>(n_sectors_) * nb * kSumFields, 0.0);
  if (samples == 0.0 || n_sectors_ == 0) return;
  for (int k = 0; k < kRawSumCount; ++k)
    merge_column(sectors_, nb * kSumFields, 0, nb, kSumFields,
                 static_cast<std::size_t>(raw_sum_offset(k)),
                 static_cast<std::size_t>(kRawSums[k].components),
                 need(arrays, subsector_name(kRawSums[k].name)));
  if (rank != 0) std::fill(sectors_.begin(), sectors_.end(), 0.0);
}

// The checkpoint's grid top is adopted: it was chosen from the fill when the averages began,
// and the same [averaging] settings must give the same bins with it; so are the ray spacing,
// probe radius and, once samples were taken, the wall margin the envelopes and sums were made
// with (before the first sample the scene's wall margin holds).
bool ToroidalAverager::restore(const Arrays& given, MPI_Comm comm) {
  const Arrays translated =
      find(given, kOldStateName) != nullptr ? from_positional(given) : Arrays{};
  const Arrays& arrays = translated.empty() ? given : translated;
  const double format = number(arrays, kFormatName);
  const std::vector<double>* top = find(arrays, kPrefix + "z_max_m");
  const ToroidalGrid g =
      ToroidalGrid::from_spacing(cfg_.r_inner_m, cfg_.r_outer_m, 0.0,
                                 top != nullptr && top->size() == 1 ? (*top)[0] : cfg_.z_top_m,
                                 cfg_.dr_m, cfg_.dz_m, grid_.wedge_rad);
  const double samples = number(arrays, kPrefix + "samples");
  auto start_afresh = [&] {  // nothing averaged yet: on the checkpoint's grid
    grid_ = g;
    material_ = std::make_unique<MaterialVolume>(grid_, cfg_.ray_spacing_m, cfg_.wall_margin_m);
    n_surface_ = grid_.nr * kSurfaceBinsPerBin;
    sectors_.assign(static_cast<std::size_t>(n_sectors_) * grid_.n_bins() * kSumFields, 0.0);
    return false;
  };
  if (format != kFormat) {
    if (samples != 0.0)
      throw std::runtime_error(
          "checkpoint: the toroidal averages are of another format (written by another sbdem "
          "version, whose averages cannot be continued)");
    return start_afresh();
  }
  const State s = read_state(arrays);
  const bool same_grid = s.nr == g.nr && s.nz == g.nz && s.r_min_m == g.r_min_m &&
                         s.r_max_m == g.r_max_m && s.z_max_m == g.z_max_m &&
                         s.wedge_rad == g.wedge_rad &&
                         s.binning == static_cast<double>(cfg_.binning);
  if (!same_grid)
    throw std::runtime_error(
        "checkpoint: the toroidal averages were taken on another grid or binning than the "
        "scene's [averaging] settings give (dr, dz, binning, sector or radii changed?)");
  for (int k = 0; k < kRawSumCount; ++k) {
    if (find(arrays, sum_name(kRawSums[k].name)) != nullptr) continue;
    if (samples == 0.0) return start_afresh();
    throw std::runtime_error("checkpoint: the toroidal averages have no sum '" +
                             std::string(kRawSums[k].name) + "' (" + kRawSums[k].what + ", array " +
                             sum_name(kRawSums[k].name) +
                             "): written by an sbdem that did not accumulate it, so its " +
                             std::to_string(static_cast<std::int64_t>(samples)) +
                             " samples cannot be continued (start a new window: --new-window)");
  }
  grid_ = g;
  cfg_.ray_spacing_m = s.ray_spacing_m;
  cfg_.probe_radius_m = s.probe_radius_m;
  if (s.samples > 0.0) cfg_.wall_margin_m = s.wall_margin_m;
  material_ = std::make_unique<MaterialVolume>(grid_, cfg_.ray_spacing_m, cfg_.wall_margin_m);
  n_surface_ = grid_.nr * kSurfaceBinsPerBin;
  material_->restore_walls(need(arrays, kEnvelopesName));
  const std::vector<double>& counts = need(arrays, kCountsName);
  double total = 0.0;
  for (double c : counts) total += c;
  if (total != s.samples)
    throw std::runtime_error(
        "checkpoint: the toroidal average arrays do not match their sample count");
  const auto nb = static_cast<std::size_t>(grid_.n_bins());
  const auto ns = static_cast<std::size_t>(n_surface_);
  const std::size_t bs = block_size();
  std::vector<double> blocks(counts.size() * bs, 0.0);
  for (int k = 0; k < kRawSumCount; ++k)
    merge_column(blocks, bs, 0, nb, kSumFields, static_cast<std::size_t>(raw_sum_offset(k)),
                 static_cast<std::size_t>(kRawSums[k].components),
                 need(arrays, sum_name(kRawSums[k].name)));
  for (const SurfaceSum& f : kSurfaceSums)
    merge_column(blocks, bs, nb * kSumFields, ns, kSurfaceFields,
                 static_cast<std::size_t>(f.offset), 1, need(arrays, surface_name(f.name)));
  int rank = 0;
  MPI_Comm_rank(comm, &rank);
  if (rank != 0) std::fill(blocks.begin(), blocks.end(), 0.0);
  restore_subsectors(arrays, s.samples, rank);
  blocks_ = std::move(blocks);
  block_counts_ = counts;
  block_length_ = static_cast<std::int64_t>(s.block_length);
  n_samples_ = static_cast<std::int64_t>(s.samples);
  t_first_s_ = s.t_first_s;
  t_last_s_ = s.t_last_s;
  return true;
}

}  // namespace sbdem
