#include "uvbrush/param/disk.h"

#include <algorithm>

#include <string>

#include "uvbrush/errors.h"

namespace uvbrush {

Disk disk_from_mesh(const TriMesh& mesh, const Connectivity& conn) {
  const int chi = conn.euler_characteristic(), b = conn.n_boundary_loops();
  require(conn.n_components() == 1 && b == 1 && chi == 1, "parameterize disk",
          "mesh is not a disk (expected 1 component, 1 boundary loop and Euler characteristic 1, got " +
              std::to_string(conn.n_components()) + " component(s), " + std::to_string(b) +
              " loop(s), chi " + std::to_string(chi) + ", genus " + std::to_string(conn.genus()) +
              "); cut it to a disk first");
  Disk d;
  std::vector<int> wedge_of(mesh.n_vertices(), -1);
  for (int v = 0; v < mesh.n_vertices(); ++v)
    if (conn.out_halfedge(v) >= 0) {
      wedge_of[v] = static_cast<int>(d.wedge_vertex.size());
      d.wedge_vertex.push_back(v);
    }
  d.mesh.V.resize(static_cast<Eigen::Index>(d.wedge_vertex.size()), 3);
  for (size_t w = 0; w < d.wedge_vertex.size(); ++w)
    d.mesh.V.row(static_cast<Eigen::Index>(w)) = mesh.V.row(d.wedge_vertex[w]);
  d.mesh.F.resize(mesh.n_faces(), 3);
  for (int f = 0; f < mesh.n_faces(); ++f)
    for (int k = 0; k < 3; ++k) d.mesh.F(f, k) = wedge_of[mesh.F(f, k)];
  for (int v : conn.boundary_loops()[0]) d.loop.push_back(wedge_of[v]);
  return d;
}

std::vector<int> interior_wedge_order(const Disk& disk, const std::vector<int>& input_order) {
  int max_v = -1;
  for (int v : disk.wedge_vertex) max_v = std::max(max_v, v);
  std::vector<int> interior(static_cast<size_t>(max_v) + 1, -1);
  std::vector<char> on_loop(static_cast<size_t>(disk.mesh.n_vertices()), 0);
  for (int w : disk.loop) on_loop[static_cast<size_t>(w)] = 1;
  for (int w = 0; w < disk.mesh.n_vertices(); ++w)
    if (!on_loop[static_cast<size_t>(w)]) interior[static_cast<size_t>(disk.wedge_vertex[static_cast<size_t>(w)])] = w;
  std::vector<int> order;
  order.reserve(input_order.size());
  for (int v : input_order)
    if (v >= 0 && v <= max_v && interior[static_cast<size_t>(v)] >= 0) order.push_back(interior[static_cast<size_t>(v)]);
  return order;
}

}  // namespace uvbrush
