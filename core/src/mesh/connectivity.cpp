#include "uvbrush/mesh/connectivity.h"

#include <algorithm>
#include <cstdint>
#include <numeric>
#include <string>

#include "uvbrush/errors.h"

namespace uvbrush {

Connectivity::Connectivity(const Eigen::MatrixX3i& F, int n_vertices) : n_vertices_(n_vertices) {
  const int nf = static_cast<int>(F.rows());
  const int nh = 3 * nf;
  to_.resize(nh);
  for (int f = 0; f < nf; ++f)
    for (int k = 0; k < 3; ++k) {
      const int v = F(f, k);
      if (v < 0 || v >= n_vertices)
        throw InvalidInput("Connectivity: face " + std::to_string(f) + " has vertex index " + std::to_string(v) +
                           " out of range [0, " + std::to_string(n_vertices) + ")");
      to_[3 * f + k] = F(f, (k + 1) % 3);
    }
  for (int f = 0; f < nf; ++f)
    if (F(f, 0) == F(f, 1) || F(f, 1) == F(f, 2) || F(f, 0) == F(f, 2))
      throw InvalidInput("Connectivity: face " + std::to_string(f) + " repeats a vertex");

  // Pair half-edges by their (min, max) keys in sorted order: a counting sort by the smaller
  // vertex, then a sort of each vertex's few half-edges by (larger vertex, half-edge). The same
  // order as sorting all (key, h) pairs, in O(F) instead of O(F log F) (1M faces: 3M pairs).
  std::vector<std::pair<std::uint64_t, int>> keys(nh);
  {
    std::vector<int> start(static_cast<size_t>(n_vertices) + 1, 0);
    for (int h = 0; h < nh; ++h) ++start[static_cast<size_t>(std::min(from(h), to_[h])) + 1];
    for (int v = 0; v < n_vertices; ++v) start[static_cast<size_t>(v) + 1] += start[static_cast<size_t>(v)];
    std::vector<int> put(start.begin(), start.end() - 1);
    for (int h = 0; h < nh; ++h) {
      const auto a = static_cast<std::uint64_t>(from(h)), b = static_cast<std::uint64_t>(to_[h]);
      keys[static_cast<size_t>(put[static_cast<size_t>(std::min(a, b))]++)] = {std::min(a, b) << 32 | std::max(a, b), h};
    }
    for (int v = 0; v < n_vertices; ++v)
      std::sort(keys.begin() + start[static_cast<size_t>(v)], keys.begin() + start[static_cast<size_t>(v) + 1]);
  }
  opposite_.assign(nh, -1);
  edge_of_.assign(nh, -1);
  for (int i = 0; i < nh;) {
    int j = i;
    while (j < nh && keys[j].first == keys[i].first) ++j;
    const int e = static_cast<int>(edge_halfedge_.size());
    const int h0 = keys[i].second;
    auto where = [&] { return "edge (" + std::to_string(from(h0)) + ", " + std::to_string(to_[h0]) + ")"; };
    if (j - i > 2)
      throw InvalidInput("Connectivity: non-manifold " + where() + " has " + std::to_string(j - i) + " faces");
    edge_halfedge_.push_back(h0);
    edge_of_[h0] = e;
    if (j - i == 2) {
      const int h1 = keys[i + 1].second;
      if (from(h0) != to_[h1])
        throw InvalidInput("Connectivity: inconsistent orientation at " + where() + " (faces " +
                           std::to_string(face(h0)) + " and " + std::to_string(face(h1)) + ")");
      opposite_[h0] = h1;
      opposite_[h1] = h0;
      edge_of_[h1] = e;
    }
    i = j;
  }

  // Outgoing half-edge per vertex, preferring the boundary one; check single fans.
  out_.assign(n_vertices, -1);
  valence_.assign(n_vertices, 0);
  std::vector<int> n_out(n_vertices, 0);
  for (int h = 0; h < nh; ++h) {
    const int v = from(h);
    ++n_out[v];
    if (out_[v] < 0 || opposite_[h] < 0) {
      if (opposite_[h] < 0 && out_[v] >= 0 && opposite_[out_[v]] < 0)
        throw InvalidInput("Connectivity: non-manifold vertex " + std::to_string(v) + " (several boundary fans)");
      out_[v] = h;
    }
  }
  n_referenced_ = 0;
  for (int v = 0; v < n_vertices; ++v) {
    if (out_[v] < 0) continue;
    ++n_referenced_;
    int count = 0;
    for (int h = out_[v]; h >= 0;) {
      ++count;
      h = next_ccw(h);
      if (h == out_[v]) break;
    }
    if (count != n_out[v])
      throw InvalidInput("Connectivity: non-manifold vertex " + std::to_string(v) + " (its faces form more than one fan)");
    valence_[v] = count + (opposite_[out_[v]] < 0 ? 1 : 0);
  }

  // Boundary loops: follow boundary half-edges; the face is on the left.
  std::vector<char> seen(nh, 0);
  for (int h = 0; h < nh; ++h) {
    if (opposite_[h] >= 0 || seen[h]) continue;
    std::vector<int> loop;
    for (int g = h; !seen[g];) {
      seen[g] = 1;
      loop.push_back(from(g));
      g = out_[to_[g]];
    }
    loops_.push_back(std::move(loop));
  }

  // Face components by flood fill over opposite half-edges.
  face_component_.assign(nf, -1);
  std::vector<int> stack;
  for (int f0 = 0; f0 < nf; ++f0) {
    if (face_component_[f0] >= 0) continue;
    stack.push_back(f0);
    face_component_[f0] = n_components_;
    while (!stack.empty()) {
      const int f = stack.back();
      stack.pop_back();
      for (int k = 0; k < 3; ++k) {
        const int o = opposite_[3 * f + k];
        if (o >= 0 && face_component_[face(o)] < 0) {
          face_component_[face(o)] = n_components_;
          stack.push_back(face(o));
        }
      }
    }
    ++n_components_;
  }
}

std::vector<int> Connectivity::outgoing(int v) const {
  std::vector<int> out;
  for (int h = out_[v]; h >= 0;) {
    out.push_back(h);
    h = next_ccw(h);
    if (h == out_[v]) break;
  }
  return out;
}

}  // namespace uvbrush
