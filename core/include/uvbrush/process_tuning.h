#pragma once

// Process-level tuning for programs that run many sparse factorisations. Not called by the
// library itself (it changes the whole process): uvbrush's own programs (the CLI, the benchmark,
// the tests) call both first thing in main(); a library user may do the same.

namespace uvbrush {

/// Process-wide tuning for repeated factorisations, called once from main(): glibc malloc keeps
/// large freed blocks in the heap (no page faults re-touching work arrays), and OpenBLAS runs one
/// thread unless OPENBLAS_NUM_THREADS says otherwise (its spinning threads cost more than they give).
void tune_allocator_for_factorizations();

/// Re-executes the program once (same argv, same pid) with glibc's malloc asking for transparent
/// huge pages (GLIBC_TUNABLES=glibc.malloc.hugetlb=1): page faults on fresh heap memory cost this
/// VM's kernel more than the factorisations themselves, and 2 MB pages make them 512x fewer
/// (measured: `uvbrush param` on a 1M-face torus 39.8 -> 27.0 s; README "Performance").
/// Does nothing when UVBRUSH_NO_HUGEPAGES is set, when the tunable is already there, or when
/// /proc/self/exe cannot be executed. Call first thing in main().
void reexec_with_transparent_huge_pages(char** argv);

}  // namespace uvbrush
