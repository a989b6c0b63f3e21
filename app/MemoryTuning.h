// FlowSculpt — process-wide memory settings for large meshes (called first thing in main).
#pragma once

namespace flowsculpt::app {

/// Large meshes allocate gigabytes of fresh pages; with transparent huge pages the kernel
/// zeroes and maps them in 2 MiB steps instead of 4 KiB ones, and memory that is freed stays
/// with the process for the next remesh instead of going back to the kernel (which would
/// fault and zero it again: on this machine that made the FV mesh 5× slower after an edit).
/// glibc takes huge pages only from GLIBC_TUNABLES at start-up, so this sets it and
/// re-executes the program once (argv unchanged). FLOWSCULPT_NO_HUGEPAGES=1 turns it all off.
void tuneMemory(char** argv);

}  // namespace flowsculpt::app
