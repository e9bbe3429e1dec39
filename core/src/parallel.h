#pragma once
// Parallel loops that run their body in place on a range of one grain or less. TBB runs such a
// range as one task too (a blocked_range no longer than its grain does not split), but setting
// that task up (a context, waking a worker) is what a small map's loops cost: the 12-face cube's
// Yoshizawa map spent about a tenth of its 17 us there. The same body on the same range gives the
// same result, so nothing depends on which path ran.
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_reduce.h>

namespace uvbrush::detail {

template <class Body>
void parallel_for(int begin, int end, int grain, const Body& body) {
  if (end - begin > grain) {
    tbb::parallel_for(tbb::blocked_range<int>(begin, end, grain), body);
  } else if (end > begin) {
    body(tbb::blocked_range<int>(begin, end, grain));
  }
}

template <class T, class Body, class Join>
T parallel_reduce(int begin, int end, int grain, const T& identity, const Body& body, const Join& join) {
  if (end - begin > grain) return tbb::parallel_reduce(tbb::blocked_range<int>(begin, end, grain), identity, body, join);
  return end > begin ? body(tbb::blocked_range<int>(begin, end, grain), identity) : identity;
}

/// tbb::parallel_deterministic_reduce: the same split and join tree for any thread count.
template <class T, class Body, class Join>
T parallel_deterministic_reduce(int begin, int end, int grain, const T& identity, const Body& body, const Join& join) {
  if (end - begin > grain)
    return tbb::parallel_deterministic_reduce(tbb::blocked_range<int>(begin, end, grain), identity, body, join);
  return end > begin ? body(tbb::blocked_range<int>(begin, end, grain), identity) : identity;
}

}  // namespace uvbrush::detail
