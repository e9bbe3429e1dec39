#include "uvbrush/param/disk.h"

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

}  // namespace uvbrush
