// See the header: two mallopt settings applied once, and malloc_trim.
#include "sbdem/core/heap.hpp"

#include <climits>

#if defined(__GLIBC__)
#include <malloc.h>
#endif

namespace sbdem {

void retain_freed_memory() {
#if defined(__GLIBC__)
  static const bool applied = [] {
    mallopt(M_MMAP_MAX, 0);              // no block gets its own mapping
    mallopt(M_TRIM_THRESHOLD, INT_MAX);  // the heap top is never given back
    return true;
  }();
  (void)applied;
#endif
}

void release_free_memory() {
#if defined(__GLIBC__)
  malloc_trim(0);
#endif
}

}  // namespace sbdem
