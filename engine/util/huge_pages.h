// Transparent huge pages for large buffers filled once (Linux madvise(MADV_HUGEPAGE); the
// default THP mode "madvise" backs only regions asked for). A one-off query copies ~70 MB of
// target descriptors into fresh memory: with 4 KiB pages, measured at 907 meshes, 19,900 page
// faults per query and 100 ms to read the set; with huge pages 4,500 and 45 ms (README
// "Queries from the store").
#pragma once

#include <cstddef>
#include <cstdint>

#if defined(__linux__)
#include <sys/mman.h>
#endif

namespace distinct::detail {

// Advises the whole 2 MiB pages inside [p, p + bytes); a hint, silently without effect
// elsewhere. Call before the memory is first touched.
inline void advise_huge_pages(const void* p, std::size_t bytes) {
#if defined(__linux__) && defined(MADV_HUGEPAGE)
  constexpr std::uintptr_t kHuge = std::uintptr_t(2) << 20;
  const std::uintptr_t a = (reinterpret_cast<std::uintptr_t>(p) + kHuge - 1) & ~(kHuge - 1);
  const std::uintptr_t e = (reinterpret_cast<std::uintptr_t>(p) + bytes) & ~(kHuge - 1);
  if (e > a) madvise(reinterpret_cast<void*>(a), e - a, MADV_HUGEPAGE);
#else
  (void)p;
  (void)bytes;
#endif
}

}  // namespace distinct::detail
