// The contact history (see the header): springs out of the lists into archives by key, through
// the rebuild's wraps and migration, and back into the new lists. Archives are kept sorted by
// key (or grouped: one lower id's entries together), so restoring is one walk per group and
// merging one walk over two sorted sequences.
#include "sbdem/contact/history.hpp"

#include <algorithm>
#include <unordered_map>
#include <utility>

namespace sbdem {

Vec3 SpringArchive::find(const PairKey& key) const {
  auto it = std::lower_bound(keys.begin(), keys.end(), key);
  if (it == keys.end() || *it != key) return {};
  return springs[static_cast<std::size_t>(it - keys.begin())];
}

Vec3 WallSpringArchive::find(std::int64_t gid) const {
  auto it = std::lower_bound(ids.begin(), ids.end(), gid);
  if (it == ids.end() || *it != gid) return {};
  return springs[static_cast<std::size_t>(it - ids.begin())];
}

// ---------------------------------------------------------------- entries with their slots

namespace {
ContactSlots slots_of(const SpringArchive& a, std::size_t e) {
  return {a.springs[e], a.rolling.empty() ? Vec3{} : a.rolling[e]};
}
ContactSlots slots_of(const WallSpringArchive& a, std::size_t e) {
  return {a.springs[e], a.rolling.empty() ? Vec3{} : a.rolling[e]};
}
// An archive of (key, slots) entries in their order; the rolling column only when rolling.
SpringArchive from_entries(const std::vector<std::pair<PairKey, ContactSlots>>& entries,
                           bool rolling) {
  SpringArchive a;
  a.keys.reserve(entries.size()), a.springs.reserve(entries.size());
  if (rolling) a.rolling.reserve(entries.size());
  for (const auto& [key, slots] : entries) {
    a.keys.push_back(key), a.springs.push_back(slots.spring);
    if (rolling) a.rolling.push_back(slots.rolling);
  }
  return a;
}
WallSpringArchive from_entries(const std::vector<std::pair<std::int64_t, ContactSlots>>& entries,
                               bool rolling) {
  WallSpringArchive a;
  for (const auto& [id, slots] : entries) {
    a.ids.push_back(id), a.springs.push_back(slots.spring);
    if (rolling) a.rolling.push_back(slots.rolling);
  }
  return a;
}
}  // namespace

// ---------------------------------------------------------------- out of and into the lists

SpringArchive archive_springs(const ParticleStore& ps, const PairList& list, ArchiveOrder order) {
  // Groups of pairs with the same first are sorted by (second's id, image) already: sort
  // the groups by first's id (unless grouped order will do), and the whole only if two
  // copies of one particle both lead groups.
  struct Group {
    std::int64_t lo;
    std::size_t begin, end;
  };
  std::vector<Group> groups;
  const std::size_t np = list.size();
  const bool rolling = !list.rolling.empty();
  auto alive = [&](std::size_t p) {
    return !(list.spring[p] == Vec3{}) || (rolling && !(list.rolling[p] == Vec3{}));
  };
  for (std::size_t b = 0; b < np;) {
    std::size_t e = b + 1;
    while (e < np && list.first[e] == list.first[b]) ++e;
    bool live = false;
    for (std::size_t p = b; p < e && !live; ++p) live = alive(p);
    if (live) groups.push_back({ps.id[list.first[b]], b, e});
    b = e;
  }
  bool copies = false;  // two groups with one first id (a particle and its seam image)
  if (order == ArchiveOrder::grouped) {
    std::int64_t top = 0;
    for (const Group& g : groups) top = std::max(top, g.lo);
    std::vector<std::uint8_t> seen(static_cast<std::size_t>(top) + 1, 0);
    for (const Group& g : groups)
      copies |= std::exchange(seen[static_cast<std::size_t>(g.lo)], 1) != 0;
  }
  if (order == ArchiveOrder::sorted || copies)
    std::sort(groups.begin(), groups.end(),
              [](const Group& x, const Group& y) { return x.lo < y.lo; });
  SpringArchive a;
  std::size_t live = 0;
  for (std::size_t p = 0; p < np; ++p) live += alive(p);
  a.keys.reserve(live), a.springs.reserve(live);
  if (rolling) a.rolling.reserve(live);
  for (const Group& g : groups)
    for (std::size_t p = g.begin; p < g.end; ++p)
      if (alive(p)) {
        a.keys.push_back({g.lo, ps.id[list.second[p]], list.image[p]});
        a.springs.push_back(list.spring[p]);
        if (rolling) a.rolling.push_back(list.rolling[p]);
      }
  if (order == ArchiveOrder::grouped && !copies) return a;  // no key twice, groups sorted
  if (!std::is_sorted(a.keys.begin(), a.keys.end())) {
    std::vector<std::pair<PairKey, ContactSlots>> entries;
    for (std::size_t e = 0; e < a.keys.size(); ++e) entries.push_back({a.keys[e], slots_of(a, e)});
    std::stable_sort(entries.begin(), entries.end(),
                     [](const auto& x, const auto& y) { return x.first < y.first; });
    a = from_entries(entries, rolling);
  }
  // Two copies of one pair carry the same spring bits: keep one.
  std::size_t kept = 0;
  for (std::size_t e = 0; e < a.keys.size(); ++e) {
    if (kept > 0 && a.keys[kept - 1] == a.keys[e]) continue;
    a.keys[kept] = a.keys[e], a.springs[kept] = a.springs[e];
    if (rolling) a.rolling[kept] = a.rolling[e];
    ++kept;
  }
  a.keys.resize(kept), a.springs.resize(kept);
  if (rolling) a.rolling.resize(kept);
  return a;
}

WallSpringArchive archive_wall_springs(const ParticleStore& ps, const WallContacts& contacts) {
  const bool rolling = !contacts.rolling.empty();
  std::vector<std::pair<std::int64_t, ContactSlots>> live;
  for (std::size_t q = 0; q < contacts.particle.size(); ++q) {
    const ContactSlots slots{contacts.spring[q], rolling ? contacts.rolling[q] : Vec3{}};
    if (!(slots.spring == Vec3{}) || !(slots.rolling == Vec3{}))
      live.push_back({ps.id[contacts.particle[q]], slots});
  }
  std::sort(live.begin(), live.end(),
            [](const auto& a, const auto& b) { return a.first < b.first; });
  return from_entries(live, rolling);
}

void restore_wall_springs(const ParticleStore& ps, const WallSpringArchive& archive,
                          WallContacts& contacts, bool rolling) {
  const std::size_t n = contacts.particle.size();
  contacts.rolling.assign(rolling ? n : 0, Vec3{});
  if (archive.ids.empty()) return;
  for (std::size_t q = 0; q < n; ++q) {
    const std::int64_t gid = ps.id[contacts.particle[q]];
    auto it = std::lower_bound(archive.ids.begin(), archive.ids.end(), gid);
    if (it == archive.ids.end() || *it != gid) {
      contacts.spring[q] = Vec3{};
      continue;
    }
    const auto e = static_cast<std::size_t>(it - archive.ids.begin());
    contacts.spring[q] = archive.springs[e];
    if (rolling && !archive.rolling.empty()) contacts.rolling[q] = archive.rolling[e];
  }
}

// Springs of the listed pairs from the archive. In a sorted or grouped archive the entries of
// one lower id are consecutive and sorted by (higher id, image), like the pairs of one first
// in the list: a table from lower id to its first entry, then a walk per group. (Global ids
// are 0..N-1, so the table is indexed by id.)
void restore_springs(const ParticleStore& ps, const SpringArchive& archive, PairList& list,
                     bool rolling) {
  const std::size_t np = list.size();
  list.spring.assign(np, Vec3{});
  list.rolling.assign(rolling ? np : 0, Vec3{});
  const bool take_rolling = rolling && !archive.rolling.empty();
  if (archive.keys.empty()) return;
  const auto no_entry = static_cast<std::uint32_t>(archive.keys.size());
  std::int64_t top = 0;  // largest lower id (the last one only in a sorted archive)
  for (const PairKey& k : archive.keys) top = std::max(top, k.lo);
  std::vector<std::uint32_t> entry_of(static_cast<std::size_t>(top) + 1, no_entry);
  for (std::size_t e = archive.keys.size(); e-- > 0;)
    entry_of[static_cast<std::size_t>(archive.keys[e].lo)] = static_cast<std::uint32_t>(e);
  for (std::size_t p = 0; p < np;) {
    const std::int64_t lo = ps.id[list.first[p]];
    const std::size_t end_of_group = [&] {
      std::size_t e = p + 1;
      while (e < np && list.first[e] == list.first[p]) ++e;
      return e;
    }();
    std::size_t e = static_cast<std::size_t>(lo) < entry_of.size()
                        ? entry_of[static_cast<std::size_t>(lo)]
                        : no_entry;
    for (; p < end_of_group; ++p) {
      const PairKey key{lo, ps.id[list.second[p]], list.image[p]};
      while (e < archive.keys.size() && archive.keys[e].lo == lo && archive.keys[e] < key) ++e;
      if (e < archive.keys.size() && archive.keys[e] == key) {
        list.spring[p] = archive.springs[e];
        if (take_rolling) list.rolling[p] = archive.rolling[e];
      }
    }
  }
}

// ---------------------------------------------------------------- merging

namespace {
// A grouped archive (each lower id's entries consecutive and sorted, one group per lower id)
// put in key order by sorting its groups, not its entries.
void sort_groups(SpringArchive& a) {
  if (std::is_sorted(a.keys.begin(), a.keys.end())) return;
  std::vector<std::pair<std::int64_t, std::size_t>> groups;  // (lower id, first entry)
  for (std::size_t e = 0; e < a.keys.size(); ++e)
    if (e == 0 || a.keys[e].lo != a.keys[e - 1].lo) groups.push_back({a.keys[e].lo, e});
  std::sort(groups.begin(), groups.end());
  std::vector<std::pair<PairKey, ContactSlots>> sorted;
  sorted.reserve(a.keys.size());
  for (const auto& [lo, begin] : groups)
    for (std::size_t e = begin; e < a.keys.size() && a.keys[e].lo == lo; ++e)
      sorted.push_back({a.keys[e], slots_of(a, e)});
  a = from_entries(sorted, !a.rolling.empty());
}

void merge_springs(SpringArchive& archive, std::vector<std::pair<PairKey, ContactSlots>>& extra,
                   bool rolling) {
  if (extra.empty()) return;
  std::sort(extra.begin(), extra.end(),
            [](const auto& x, const auto& y) { return x.first < y.first; });
  sort_groups(archive);
  // One sorted walk over both (a key in both carries the same bits: kept once).
  std::vector<std::pair<PairKey, ContactSlots>> merged;
  merged.reserve(archive.keys.size() + extra.size());
  auto put = [&](const PairKey& k, ContactSlots s) {
    if (!merged.empty() && merged.back().first == k) return;
    merged.push_back({k, s});
  };
  std::size_t a = 0, x = 0;
  while (a < archive.keys.size() || x < extra.size()) {
    if (x == extra.size() || (a < archive.keys.size() && !(extra[x].first < archive.keys[a])))
      put(archive.keys[a], slots_of(archive, a)), ++a;
    else
      put(extra[x].first, extra[x].second), ++x;
  }
  archive = from_entries(merged, rolling);
}

void merge_wall_springs(WallSpringArchive& archive,
                        std::vector<std::pair<std::int64_t, ContactSlots>>& extra, bool rolling) {
  if (extra.empty()) return;
  for (std::size_t e = 0; e < archive.ids.size(); ++e)
    extra.push_back({archive.ids[e], slots_of(archive, e)});
  std::sort(extra.begin(), extra.end(),
            [](const auto& a, const auto& b) { return a.first < b.first; });
  extra.erase(std::unique(extra.begin(), extra.end(),
                          [](const auto& a, const auto& b) { return a.first == b.first; }),
              extra.end());
  archive = from_entries(extra, rolling);
}
}  // namespace

// ---------------------------------------------------------------- the periodic wedge

void rotate_wraps(const std::vector<WrapRecord>& wraps, const WedgeTransform& wedge,
                  ContactHistory& history) {
  if (wraps.empty()) return;
  std::unordered_map<std::int64_t, int> img;
  for (const auto& w : wraps) img[w.id] = w.image;
  auto wrap_of = [&](std::int64_t id) {
    auto it = img.find(id);
    return it == img.end() ? 0 : it->second;
  };
  // Both slots are vectors of the wedge's frame (the rolling angle an axial one: a rotation
  // about z turns it the same way).
  auto turned = [&](int k, ContactSlots s) {
    return ContactSlots{wedge.apply(k, s.spring), wedge.apply(k, s.rolling)};
  };
  std::vector<std::pair<PairKey, ContactSlots>> kept;
  for (std::size_t e = 0; e < history.pairs.keys.size(); ++e) {
    PairKey k = history.pairs.keys[e];
    const int w_lo = wrap_of(k.lo), w_hi = wrap_of(k.hi);
    const int image = k.image + w_lo - w_hi;
    if (image < -1 || image > 1) continue;
    k.image = static_cast<std::int8_t>(image);
    kept.push_back({k, turned(w_lo, slots_of(history.pairs, e))});
  }
  std::sort(kept.begin(), kept.end(),
            [](const auto& a, const auto& b) { return a.first < b.first; });
  history.pairs = from_entries(kept, history.rolling);
  for (auto& wa : history.walls)
    for (std::size_t e = 0; e < wa.ids.size(); ++e) {
      wa.springs[e] = wedge.apply(wrap_of(wa.ids[e]), wa.springs[e]);
      if (!wa.rolling.empty()) wa.rolling[e] = wedge.apply(wrap_of(wa.ids[e]), wa.rolling[e]);
    }
}

// ---------------------------------------------------------------- migration

const unsigned char* SpringMail::unpack(unsigned char tag, const unsigned char* p) {
  const bool rolling = tag == kRollingPairTag || tag == kRollingWallTag;
  if (tag == kPairTag || tag == kRollingPairTag) {
    const auto key = get<PairKey>(p);
    ContactSlots s{get<Vec3>(p), {}};
    if (rolling) s.rolling = get<Vec3>(p);
    pairs_.push_back({key, s});
  } else {
    const auto w = static_cast<std::size_t>(get<std::int32_t>(p));
    const auto id = get<std::int64_t>(p);
    ContactSlots s{get<Vec3>(p), {}};
    if (rolling) s.rolling = get<Vec3>(p);
    walls_[w].push_back({id, s});
  }
  return p;
}

void SpringMail::merge_into(ContactHistory& history) {
  merge_springs(history.pairs, pairs_, history.rolling);
  for (std::size_t w = 0; w < history.walls.size(); ++w)
    merge_wall_springs(history.walls[w], walls_[w], history.rolling);
}

}  // namespace sbdem
