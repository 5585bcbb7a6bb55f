// The node's memory policy (runtime/resident_heap.hpp): glibc takes both settings.
#include <gtest/gtest.h>

#include <cstdlib>

#include "stylecast/runtime/resident_heap.hpp"

#if defined(__has_feature)
#if __has_feature(address_sanitizer)
#define STYLECAST_UNDER_ASAN 1
#endif
#endif
#if defined(__SANITIZE_ADDRESS__)
#define STYLECAST_UNDER_ASAN 1
#endif

namespace stylecast::runtime {
namespace {

// Not built under ASan: its allocator replaces glibc's, and mallopt is not its (a skipped test
// would fail CI's no-skip rule).
#ifndef STYLECAST_UNDER_ASAN
TEST(ResidentHeap, GlibcTakesTheSettingsAndMemoryStillComesAndGoes) {
  // A threshold above glibc's maximum (32 MB on 64-bit) would be refused: this checks the values.
  ASSERT_TRUE(keep_heap_resident());
  for (int i = 0; i < 3; ++i) {  // a tick's large blocks, now from the heap
    void* p = std::malloc(std::size_t{4} << 20);
    ASSERT_NE(p, nullptr);
    static_cast<char*>(p)[0] = 1;
    std::free(p);
  }
}
#endif

}  // namespace
}  // namespace stylecast::runtime
