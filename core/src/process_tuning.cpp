#include "uvbrush/process_tuning.h"

#include <dlfcn.h>
#include <malloc.h>
#include <unistd.h>

#include <cstdlib>
#include <string>

namespace uvbrush {

void tune_allocator_for_factorizations() {
  // Every numeric factorisation allocates and frees large work arrays. glibc would return them
  // to the kernel each time (mmap/trim), and the page faults of re-touching them cost about as
  // much as the factorisation itself on a VM; keeping the memory in the heap halves solve time.
  mallopt(M_MMAP_THRESHOLD, 1 << 30);
  mallopt(M_TRIM_THRESHOLD, 1 << 30);
  mallopt(M_TOP_PAD, 256 << 20);
  // OpenBLAS's threads spin (sched_yield) between the small dense kernels of UMFPACK's fronts and
  // take the second core from TBB and the main thread: one BLAS thread measured 18% faster on the
  // 100k-face cut. Looked up at run time: the BLAS may be another implementation.
  using SetThreads = void (*)(int);
  if (auto set = reinterpret_cast<SetThreads>(::dlsym(RTLD_DEFAULT, "openblas_set_num_threads")))
    if (!std::getenv("OPENBLAS_NUM_THREADS")) set(1);
}

void reexec_with_transparent_huge_pages(char** argv) {
  if (std::getenv("UVBRUSH_NO_HUGEPAGES") || std::getenv("UVBRUSH_HUGEPAGES_TRIED")) return;
  const char* old = std::getenv("GLIBC_TUNABLES");
  const std::string current = old ? old : "";
  if (current.find("glibc.malloc.hugetlb") != std::string::npos) return;
  const std::string tunables = current.empty() ? "glibc.malloc.hugetlb=1" : current + ":glibc.malloc.hugetlb=1";
  if (::setenv("GLIBC_TUNABLES", tunables.c_str(), 1) != 0 || ::setenv("UVBRUSH_HUGEPAGES_TRIED", "1", 1) != 0) return;
  ::execv("/proc/self/exe", argv);
  // Not executable (no /proc?): carry on as we are, with the environment as it was.
  if (old) ::setenv("GLIBC_TUNABLES", old, 1);
  else ::unsetenv("GLIBC_TUNABLES");
}

}  // namespace uvbrush
