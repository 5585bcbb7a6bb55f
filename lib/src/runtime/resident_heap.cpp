// The node's memory policy (runtime/resident_heap.hpp).
#include "stylecast/runtime/resident_heap.hpp"

#include <malloc.h>

namespace stylecast::runtime {

bool keep_heap_resident() {
  // 32 MB is glibc's largest mmap threshold (HEAP_MAX_SIZE / 2 on 64-bit); the trim threshold
  // keeps up to 1 GB of freed memory at the top of the heap.
  const bool mmap_ok = mallopt(M_MMAP_THRESHOLD, 32 << 20) == 1;
  const bool trim_ok = mallopt(M_TRIM_THRESHOLD, 1 << 30) == 1;
  return mmap_ok && trim_ok;
}

}  // namespace stylecast::runtime
