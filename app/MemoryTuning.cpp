#include "app/MemoryTuning.h"

#include <cstdlib>
#include <malloc.h>
#include <unistd.h>

namespace flowsculpt::app {

void tuneMemory(char** argv) {
    if (std::getenv("FLOWSCULPT_NO_HUGEPAGES")) return;
    if (!std::getenv("GLIBC_TUNABLES")) {
        ::setenv("GLIBC_TUNABLES", "glibc.malloc.hugetlb=1", 1);
        ::execv("/proc/self/exe", argv);  // returns only on failure: carry on without
    }
    // Keep freed memory for reuse: no mmap'ed chunks (munmap returns them), no trimming.
    ::mallopt(M_MMAP_MAX, 0);
    ::mallopt(M_TRIM_THRESHOLD, -1);
}

}  // namespace flowsculpt::app
