// Contact history: the tangential springs, first-class data with one home (STYLE: LAMMPS
// fix neigh/history, MercuryDPM AngledPeriodicBoundary). While a list lives, a pair's spring
// sits in the pair list and a wall contact's in the wall list; across a rebuild (and in a
// checkpoint) they are kept here, by key:
//   a pair spring by PairKey (lower global id, higher id, the wedge image bringing the higher
//   id into the lower's frame), the spring expressed in the lower id's frame; the other
//   particle sees it as the negative, rotated into its own frame (the pair pass does that);
//   a wall spring by the particle's id, in the particle's frame.
// The life of a spring across a rebuild, in the engine's order:
//   archive        the springs of the contacts alive (non-zero) out of the lists;
//   rotate_wraps   a particle wrapped back into the wedge turns its frame by the wedge angle,
//                  and its springs with it (the lower id's wrap), and every wrap changes the
//                  pair's relative image;
//   migration      the springs travel with their particles to the new owner (SpringMail: the
//                  wire records, merged on arrival);
//   restore        into the new lists, by key.
// Keys seen twice (a pair held by two ranks, a particle and its seam image) carry the same
// bits: merging keeps one.
#pragma once
#include <cstdint>
#include <utility>
#include <vector>

#include "sbdem/core/bytes.hpp"
#include "sbdem/core/vec3.hpp"
#include "sbdem/geometry/wedge.hpp"
#include "sbdem/neighbors/pair_list.hpp"
#include "sbdem/neighbors/wall_list.hpp"
#include "sbdem/particles/particle_store.hpp"

namespace sbdem {

struct PairKey {
  std::int64_t lo, hi;  // global ids, lo < hi
  std::int8_t image;    // rotation bringing hi into lo's frame
  auto operator<=>(const PairKey&) const = default;
};

// Pair springs by key, sorted by key (or grouped, see archive_springs).
// The history slots of one contact, as the archives and the wire carry them.
struct ContactSlots {
  Vec3 spring;   // m, tangential spring
  Vec3 rolling;  // rad, rolling angle (zero without rolling)
};

struct SpringArchive {
  std::vector<PairKey> keys;
  std::vector<Vec3> springs;  // m, in lo's frame
  std::vector<Vec3> rolling;  // rad, rolling angles in lo's frame (rolling laws), else empty
  // Spring stored for key, or zero when the pair had none (sorted archives).
  Vec3 find(const PairKey& key) const;
};

// Springs of one wall's contacts by particle id (sorted).
struct WallSpringArchive {
  std::vector<std::int64_t> ids;
  std::vector<Vec3> springs;  // m, in the particle's frame
  std::vector<Vec3> rolling;  // rad, rolling angles (rolling laws), else empty
  Vec3 find(std::int64_t id) const;
};

// Every spring of this rank: its pairs, and one archive per wall (in wall order). What the
// engine carries across a rebuild and what a checkpoint stores (the union over the ranks).
// A second slot, the rolling angle, is carried beside each spring when `rolling` (a law with
// rolling resistance: contact/rolling.hpp): every step below treats it as the spring (the
// wedge rotates it, it travels and merges with its key, a contact is alive when either slot is
// non-zero).
struct ContactHistory {
  SpringArchive pairs;
  std::vector<WallSpringArchive> walls;
  bool rolling = false;  // every archive carries a rolling angle per entry
};

// ---------------------------------------------------------------- out of and into the lists

// Springs (and rolling angles, when the list has them) of the pairs currently in contact (a
// non-zero slot). sorted: by key (what
// SpringArchive promises; for checkpoints and find()). grouped: each lower id's entries
// together and sorted, the groups in list order (a cheaper archive that only restore_springs
// and the rebuild's wrap and migration steps take; they sort it when they change it). A
// grouped archive holds no key twice.
enum class ArchiveOrder { sorted, grouped };
SpringArchive archive_springs(const ParticleStore& ps, const PairList& list,
                              ArchiveOrder order = ArchiveOrder::sorted);
WallSpringArchive archive_wall_springs(const ParticleStore& ps, const WallContacts& contacts);

// The listed pairs' springs from a sorted or grouped archive (zero for a key it lacks); with
// rolling, the rolling angles too (the lists then hold one per contact, else none).
void restore_springs(const ParticleStore& ps, const SpringArchive& archive, PairList& list,
                     bool rolling = false);
void restore_wall_springs(const ParticleStore& ps, const WallSpringArchive& archive,
                          WallContacts& contacts, bool rolling = false);

// ---------------------------------------------------------------- the periodic wedge

// A particle rotated back into the wedge at a rebuild (Domain::wrap_owned reports them).
struct WrapRecord {
  std::int64_t id;
  int image;  // rotation applied to its state, in wedge steps
};

// Re-express the springs after wraps: a wrapped lower-id particle rotates its frame (and
// the pair spring with it, and its wall springs); either wrap changes the pair's relative
// image (a pair whose image leaves -1..1 is dropped). With any wrap the pair archive comes
// out sorted (without one it is left as it was).
void rotate_wraps(const std::vector<WrapRecord>& wraps, const WedgeTransform& wedge,
                  ContactHistory& history);

// ---------------------------------------------------------------- migration

// The springs that travel with particles leaving this rank: a pair spring goes to the new
// owner of either particle (both, when they leave for two ranks), a wall spring to its
// particle's. Records on the wire, appended to the buffer of the destination rank (the one
// the particles travel in, whose own records have other tags):
//   'S' PairKey Vec3                  a pair spring (key, spring in lo's frame)
//   'W' int32 wall, int64 id, Vec3    a wall spring
//   'R', 'V': as 'S', 'W' with a second Vec3, the rolling angle (a history with rolling)
class SpringMail {
 public:
  static constexpr unsigned char kPairTag = 'S';
  static constexpr unsigned char kWallTag = 'W';
  static constexpr unsigned char kRollingPairTag = 'R';
  static constexpr unsigned char kRollingWallTag = 'V';

  explicit SpringMail(std::size_t n_walls) : walls_(n_walls) {}

  // Appends the records of the springs whose particle leaves (dest_of(id) >= 0: the rank it
  // goes to, -1: it stays) to out[rank].
  template <class DestOf>
  static void pack(const ContactHistory& history, DestOf dest_of, std::vector<Bytes>& out);
  // Reads the record that tag (one of the four) starts at p (just past the tag); returns the
  // position past the record.
  const unsigned char* unpack(unsigned char tag, const unsigned char* p);
  // The springs received, merged into history (a key in both is kept once).
  void merge_into(ContactHistory& history);

 private:
  std::vector<std::pair<PairKey, ContactSlots>> pairs_;
  std::vector<std::vector<std::pair<std::int64_t, ContactSlots>>> walls_;
};

template <class DestOf>
void SpringMail::pack(const ContactHistory& history, DestOf dest_of, std::vector<Bytes>& out) {
  const SpringArchive& pairs = history.pairs;
  const bool rolling = history.rolling;
  for (std::size_t e = 0; e < pairs.keys.size(); ++e) {
    const int q_lo = dest_of(pairs.keys[e].lo), q_hi = dest_of(pairs.keys[e].hi);
    for (int q : {q_lo, q_hi == q_lo ? -1 : q_hi}) {
      if (q < 0) continue;
      out[q].push_back(rolling ? kRollingPairTag : kPairTag);
      put(out[q], pairs.keys[e]);
      put(out[q], pairs.springs[e]);
      if (rolling) put(out[q], pairs.rolling[e]);
    }
  }
  for (std::size_t w = 0; w < history.walls.size(); ++w) {
    const WallSpringArchive& a = history.walls[w];
    for (std::size_t e = 0; e < a.ids.size(); ++e) {
      const int q = dest_of(a.ids[e]);
      if (q < 0) continue;
      out[q].push_back(rolling ? kRollingWallTag : kWallTag);
      put(out[q], static_cast<std::int32_t>(w));
      put(out[q], a.ids[e]);
      put(out[q], a.springs[e]);
      if (rolling) put(out[q], a.rolling[e]);
    }
  }
}

}  // namespace sbdem
