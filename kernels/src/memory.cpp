// Large buffers faulted in at once (soa.hpp: allocate_aligned).
#include "bmm/kernels/soa.hpp"

#include <cstdint>
#include <new>

#if defined(__linux__)
#include <sys/mman.h>
#include <unistd.h>
#endif

namespace bmm::detail {

void* allocate_aligned(std::size_t bytes, std::size_t alignment) {
  void* p = ::operator new(bytes, std::align_val_t{alignment});
#if defined(__linux__) && defined(MADV_POPULATE_WRITE)
  if (bytes >= kPopulateBytes) {
    // The whole pages inside [p, p + bytes), faulted in writable by one call instead of one page
    // fault each on first touch (costly on virtual machines). An older kernel (EINVAL) or a
    // refusal changes nothing: the pages then fault in on first touch as usual.
    const auto page = static_cast<std::uintptr_t>(::sysconf(_SC_PAGESIZE));
    const auto begin = (reinterpret_cast<std::uintptr_t>(p) + page - 1) / page * page;
    const auto end = (reinterpret_cast<std::uintptr_t>(p) + bytes) / page * page;
    if (end > begin) ::madvise(reinterpret_cast<void*>(begin), end - begin, MADV_POPULATE_WRITE);
  }
#endif
  return p;
}

}  // namespace bmm::detail
