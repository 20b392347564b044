// Keeping freed memory in the process: the neighbour-list rebuild allocates and frees tens of
// megabytes of work arrays every few dozen steps. By default glibc gives large blocks back to
// the kernel (mmap'd blocks, and the top of the heap beyond the trim threshold), and the next
// rebuild faults them in again page by page; on the virtual machines we measured that made
// the list build 1.8x slower (24 ms instead of 13.5 ms per rebuild of the 37,000-sphere ring).
// retain_freed_memory() tells glibc to serve every block from the heap and keep what is freed
// (the resident size then stays at its peak, which is what a run needs anyway).
#pragma once

namespace sbdem {

// Idempotent; a no-op with a C library other than glibc.
void retain_freed_memory();
// Give the heap's free memory back to the kernel once (after the set-up, whose transient
// copies of the whole packing the run never needs again); a no-op without glibc.
void release_free_memory();

}  // namespace sbdem
