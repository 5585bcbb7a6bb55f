#pragma once
// The node's memory policy: freed memory stays in the process.

namespace stylecast::runtime {

/// Tells glibc's malloc to keep what is freed: no trimming of the heap's top, and blocks up to
/// 32 MB from the heap rather than from mmap. A tick of many subjects builds matrices of
/// hundreds of KB (a batch's inputs, gates and outputs); by default each is mapped fresh from
/// the kernel and unmapped again every tick, and a page fault costs microseconds (more in a
/// VM): bench_node measured a third of a 300-subject tick in memset and page faults. After the
/// first ticks the steady state reuses the same memory. Process-wide; call once at start-up.
/// False when the C library refused a setting.
bool keep_heap_resident();

}  // namespace stylecast::runtime
