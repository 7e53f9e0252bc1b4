#pragma once
// Thread control. Every parallel stage uses oneTBB and must give the same bytes whatever the
// thread count: partition work into fixed-size chunks (not TBB's adaptive ranges) whenever the
// result depends on the partition, and combine chunk results in chunk order.

#include <cstddef>

namespace cleanpath {

/// Limit oneTBB to `n` worker threads for the rest of the process (0 = all cores).
void set_thread_count(int n);
/// The thread count in force.
int thread_count();

/// Fixed chunking used by deterministic parallel loops: [begin, end) split in chunks of `grain`.
inline std::size_t chunk_count(std::size_t n, std::size_t grain) { return (n + grain - 1) / grain; }

}  // namespace cleanpath
