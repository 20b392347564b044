// The dataset views of a checkpoint (layout.hpp): the particle fields from the one field
// list, the pair springs, each wall's springs, the named arrays, in file order.
#include "layout.hpp"

namespace sbdem::checkpoint_io {

std::string wall_group(std::size_t w) {
  return "/springs/walls/" + std::to_string(w);
}

SpringColumns columns_of(const ContactHistory& s) {
  SpringColumns c;
  for (std::size_t e = 0; e < s.pairs.keys.size(); ++e) {
    c.lo.push_back(s.pairs.keys[e].lo);
    c.hi.push_back(s.pairs.keys[e].hi);
    c.image.push_back(s.pairs.keys[e].image);
  }
  c.spring = s.pairs.springs;
  c.rolling = s.rolling;
  if (c.rolling) c.rolling_angle = s.pairs.rolling;
  for (const auto& w : s.walls) {
    c.wall_id.push_back(w.ids);
    c.wall_spring.push_back(w.springs);
    if (c.rolling) c.wall_rolling.push_back(w.rolling);
  }
  return c;
}

std::vector<DatasetView> particle_views(const ParticleStore& ps, std::int64_t first,
                                        std::int64_t total) {
  std::vector<DatasetView> v;
#define SBDEM_VIEW_FIELD(type, name, doc) \
  v.push_back({"/particles/" #name, ps.name.data(), sizeof(type), ps.name.size(), first, total});
  SBDEM_PARTICLE_STATE_FIELDS(SBDEM_VIEW_FIELD)
#undef SBDEM_VIEW_FIELD
  return v;
}

std::vector<DatasetView> spring_views(const SpringColumns& c, std::int64_t pair_first,
                                      std::int64_t pair_total,
                                      const std::vector<std::int64_t>& wall_first,
                                      const std::vector<std::int64_t>& wall_total) {
  std::vector<DatasetView> v;
  const std::size_t m = c.lo.size();
  v.push_back({"/springs/pairs/lo", c.lo.data(), 8, m, pair_first, pair_total});
  v.push_back({"/springs/pairs/hi", c.hi.data(), 8, m, pair_first, pair_total});
  v.push_back({"/springs/pairs/image", c.image.data(), 1, m, pair_first, pair_total});
  v.push_back({"/springs/pairs/spring", c.spring.data(), 24, m, pair_first, pair_total});
  if (c.rolling)
    v.push_back({"/springs/pairs/rolling", c.rolling_angle.data(), 24, m, pair_first, pair_total});
  for (std::size_t w = 0; w < c.wall_id.size(); ++w) {
    const std::size_t k = c.wall_id[w].size();
    v.push_back({wall_group(w) + "/id", c.wall_id[w].data(), 8, k, wall_first[w], wall_total[w]});
    v.push_back(
        {wall_group(w) + "/spring", c.wall_spring[w].data(), 24, k, wall_first[w], wall_total[w]});
    if (c.rolling)
      v.push_back({wall_group(w) + "/rolling", c.wall_rolling[w].data(), 24, k, wall_first[w],
                   wall_total[w]});
  }
  return v;
}

void add_array_views(std::vector<DatasetView>& v, const std::string& group,
                     const NamedArrays& arrays) {
  for (const auto& [name, values] : arrays)
    v.push_back({group + name, values.data(), sizeof(double), values.size(), 0,
                 static_cast<std::int64_t>(values.size())});
}

}  // namespace sbdem::checkpoint_io
