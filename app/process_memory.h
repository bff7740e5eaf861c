#pragma once
// Memory set-up every otquad executable makes first, before any solver runs (why in the .cpp).
// Process-wide settings, so they live here and not in core/.

namespace otquad::app {

// Keeps big solver blocks in the heap between Newton steps, and asks glibc for transparent huge
// pages: unless GLIBC_TUNABLES is already set or OTQUAD_NO_HUGEPAGES is, re-executes the
// program (/proc/self/exe, same argv and pid) once with GLIBC_TUNABLES=glibc.malloc.hugetlb=1.
// Returns when it did not re-execute (also when exec fails: the run goes on without).
// Under valgrind set OTQUAD_NO_HUGEPAGES=1: the re-executed program would leave the tool.
void configure_process_memory(char** argv);

}  // namespace otquad::app
