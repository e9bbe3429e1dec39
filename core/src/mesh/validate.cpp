#include "uvbrush/mesh/validate.h"

#include <sstream>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numeric>
#include <string>

#include "uvbrush/errors.h"
#include "uvbrush/mesh/connectivity.h"

namespace uvbrush {
namespace {

std::string s(long long x) { return std::to_string(x); }

struct EdgeUse {
  std::uint64_t key;
  int face;
  bool forward;  // traversed from the smaller to the larger vertex index
};

std::vector<EdgeUse> edge_uses(const Eigen::MatrixX3i& F) {
  std::vector<EdgeUse> uses;
  uses.reserve(3 * F.rows());
  for (int f = 0; f < F.rows(); ++f)
    for (int k = 0; k < 3; ++k) {
      const auto a = static_cast<std::uint64_t>(F(f, k)), b = static_cast<std::uint64_t>(F(f, (k + 1) % 3));
      uses.push_back({std::min(a, b) << 32 | std::max(a, b), f, a < b});
    }
  std::sort(uses.begin(), uses.end(), [](const EdgeUse& x, const EdgeUse& y) {
    return x.key != y.key ? x.key < y.key : x.face < y.face;
  });
  return uses;
}

int find(std::vector<int>& p, int x) {
  while (p[x] != x) x = p[x] = p[p[x]];
  return x;
}

// Orientation propagation over edges with exactly two faces. Returns per-face flip flags, or
// nullopt-like empty vector when the surface is non-orientable (first conflict in *conflict).
std::vector<char> orientation_flips(const Eigen::MatrixX3i& F, const std::vector<EdgeUse>& uses,
                                    int* conflict_face) {
  const int nf = static_cast<int>(F.rows());
  std::vector<std::vector<std::pair<int, bool>>> adj(nf);  // (neighbour, same direction)
  for (size_t i = 0; i < uses.size();) {
    size_t j = i;
    while (j < uses.size() && uses[j].key == uses[i].key) ++j;
    if (j - i == 2) {
      const bool same = uses[i].forward == uses[i + 1].forward;
      adj[uses[i].face].push_back({uses[i + 1].face, same});
      adj[uses[i + 1].face].push_back({uses[i].face, same});
    }
    i = j;
  }
  std::vector<char> flip(nf, 0), seen(nf, 0);
  std::vector<int> stack;
  for (int f0 = 0; f0 < nf; ++f0) {
    if (seen[f0]) continue;
    seen[f0] = 1;
    stack.push_back(f0);
    while (!stack.empty()) {
      const int f = stack.back();
      stack.pop_back();
      for (auto [g, same] : adj[f]) {
        const char want = static_cast<char>(flip[f] ^ (same ? 1 : 0));
        if (!seen[g]) {
          seen[g] = 1;
          flip[g] = want;
          stack.push_back(g);
        } else if (flip[g] != want) {
          *conflict_face = g;
          return {};
        }
      }
    }
  }
  return flip;
}

}  // namespace

MeshReport validate(const TriMesh& mesh) {
  MeshReport r;
  const int nv = mesh.n_vertices(), nf = mesh.n_faces();
  auto add = [&](ProblemKind k, bool fatal, int count, std::string msg) {
    r.problems.push_back({k, fatal, count, std::move(msg)});
  };
  if (nf == 0) {
    add(ProblemKind::Empty, true, 0, "mesh has no faces");
    return r;
  }
  for (int v = 0; v < nv; ++v)
    if (!mesh.V.row(v).allFinite()) {
      add(ProblemKind::NonFinite, true, 1, "vertex " + s(v) + " has a NaN or Inf coordinate");
      return r;
    }
  for (int f = 0; f < nf; ++f)
    for (int k = 0; k < 3; ++k)
      if (mesh.F(f, k) < 0 || mesh.F(f, k) >= nv) {
        add(ProblemKind::IndexOutOfRange, true, 1,
            "face " + s(f) + " has vertex index " + s(mesh.F(f, k)) + " out of range [0, " + s(nv) + ")");
        return r;
      }

  // Faces with a repeated vertex are dropped for all further checks.
  TriMesh m;
  m.V = mesh.V;
  std::vector<int> keep;
  int first_rep = -1;
  for (int f = 0; f < nf; ++f) {
    const auto t = mesh.F.row(f);
    if (t(0) == t(1) || t(1) == t(2) || t(0) == t(2)) {
      if (first_rep < 0) first_rep = f;
    } else {
      keep.push_back(f);
    }
  }
  if (first_rep >= 0)
    add(ProblemKind::RepeatedVertex, false, nf - static_cast<int>(keep.size()),
        s(nf - static_cast<long long>(keep.size())) + " face(s) repeat a vertex, first face " +
            s(first_rep) + " (dropped)");
  m.F.resize(static_cast<Eigen::Index>(keep.size()), 3);
  for (size_t i = 0; i < keep.size(); ++i) m.F.row(static_cast<Eigen::Index>(i)) = mesh.F.row(keep[i]);
  if (m.n_faces() == 0) {
    add(ProblemKind::Empty, true, 0, "mesh has no valid faces");
    return r;
  }

  // Areas of the mesh scaled to a unit box: the test is scale-free, and coordinates of 1e+150 or
  // 1e-150 (whose squares overflow or underflow) are not taken for zero-area faces.
  Eigen::VectorXd A(m.n_faces());
  {
    const Eigen::RowVector3d lo = m.V.colwise().minCoeff(), hi = m.V.colwise().maxCoeff();
    const double extent = (hi - lo).cwiseAbs().maxCoeff();
    const double unit = extent > 0 && std::isfinite(extent) ? 1 / extent : 1;
    for (int f = 0; f < m.n_faces(); ++f) {
      const Eigen::RowVector3d a = (m.V.row(m.F(f, 0)) - lo) * unit, b = (m.V.row(m.F(f, 1)) - lo) * unit,
                               c = (m.V.row(m.F(f, 2)) - lo) * unit;
      A(f) = 0.5 * (b - a).cross(c - a).norm();
    }
    if (extent > 0 && !(extent >= kMinExtent && extent <= kMaxExtent)) {
      std::ostringstream msg;
      msg << "the mesh is " << extent << " units across, outside [" << kMinExtent << ", " << kMaxExtent
          << "] where double precision holds its squared lengths: scale it";
      add(ProblemKind::Scale, true, 1, msg.str());
    }
  }
  const double mean_area = A.mean();
  int n_zero = 0, first_zero = -1;
  for (int f = 0; f < m.n_faces(); ++f)
    if (!(A(f) > 1e-14 * mean_area)) {
      if (first_zero < 0) first_zero = keep[f];
      ++n_zero;
    }
  if (n_zero > 0)
    add(ProblemKind::ZeroArea, true, n_zero,
        s(n_zero) + " zero-area face(s), first face " + s(first_zero));

  const auto uses = edge_uses(m.F);
  int n_nm = 0;
  std::string first_nm;
  for (size_t i = 0; i < uses.size();) {
    size_t j = i;
    while (j < uses.size() && uses[j].key == uses[i].key) ++j;
    if (j - i > 2) {
      if (n_nm == 0)
        first_nm = "edge (" + s(static_cast<long long>(uses[i].key >> 32)) + ", " +
                   s(static_cast<long long>(uses[i].key & 0xffffffffu)) + ") has " + s(static_cast<long long>(j - i)) + " faces";
      ++n_nm;
    }
    i = j;
  }
  if (n_nm > 0) add(ProblemKind::NonManifoldEdge, true, n_nm, s(n_nm) + " non-manifold edge(s), first " + first_nm);

  // Components through shared vertices (what a user sees as separate pieces).
  std::vector<int> parent(nv);
  std::iota(parent.begin(), parent.end(), 0);
  std::vector<char> referenced(nv, 0);
  for (int f = 0; f < m.n_faces(); ++f)
    for (int k = 0; k < 3; ++k) {
      referenced[m.F(f, k)] = 1;
      parent[find(parent, m.F(f, k))] = find(parent, m.F(f, (k + 1) % 3));
    }
  int n_unref = 0, first_unref = -1;
  for (int v = 0; v < nv; ++v) {
    if (!referenced[v]) {
      if (first_unref < 0) first_unref = v;
      ++n_unref;
      continue;
    }
    ++r.referenced_vertices;
    if (find(parent, v) == v) ++r.components;
  }
  if (r.components > 1)
    add(ProblemKind::SeveralComponents, true, r.components,
        "mesh has " + s(r.components) + " connected components (expected 1)");
  if (n_unref > 0)
    add(ProblemKind::UnreferencedVertices, false, n_unref,
        s(n_unref) + " unreferenced vertex(es), first vertex " + s(first_unref) + " (kept, no UV)");
  if (n_nm > 0) return r;

  int conflict = -1;
  const auto flips = orientation_flips(m.F, uses, &conflict);
  if (flips.empty()) {
    add(ProblemKind::NonOrientable, true, 1, "mesh is not orientable (conflict at face " + s(keep[conflict]) + ")");
    return r;
  }
  const int n_flip = static_cast<int>(std::count(flips.begin(), flips.end(), 1));
  if (n_flip > 0) {
    add(ProblemKind::InconsistentOrientation, false, n_flip,
        "inconsistent orientation: " + s(n_flip) + " face(s) reversed (repaired), first face " +
            s(keep[std::find(flips.begin(), flips.end(), 1) - flips.begin()]));
    for (int f = 0; f < m.n_faces(); ++f)
      if (flips[f]) std::swap(m.F(f, 1), m.F(f, 2));
  }
  try {
    const Connectivity conn(m.F, nv);
    r.manifold = true;
    r.boundary_loops = conn.n_boundary_loops();
    r.euler_characteristic = conn.euler_characteristic();
    r.genus = (2 * r.components - conn.euler_characteristic() - conn.n_boundary_loops()) / 2;
  } catch (const InvalidInput& e) {
    std::string msg = e.what();
    const auto pos = msg.find(": ");
    if (pos != std::string::npos) msg = msg.substr(pos + 2);
    add(ProblemKind::NonManifoldVertex, true, 1, msg);
  }
  return r;
}

RepairResult prepare_mesh(const TriMesh& mesh) {
  const MeshReport report = validate(mesh);
  for (const MeshProblem& p : report.problems)
    if (p.fatal) throw InvalidInput("mesh: " + p.message);
  RepairResult out;
  out.mesh.V = mesh.V;
  for (int f = 0; f < mesh.n_faces(); ++f) {
    const auto t = mesh.F.row(f);
    if (t(0) != t(1) && t(1) != t(2) && t(0) != t(2)) out.kept_faces.push_back(f);
  }
  out.mesh.F.resize(static_cast<Eigen::Index>(out.kept_faces.size()), 3);
  for (size_t i = 0; i < out.kept_faces.size(); ++i)
    out.mesh.F.row(static_cast<Eigen::Index>(i)) = mesh.F.row(out.kept_faces[i]);
  // validate() has already found the orientation of the kept faces: recompute it only when it
  // reported faces to reverse.
  const bool reorient = std::any_of(report.problems.begin(), report.problems.end(),
                                    [](const MeshProblem& p) { return p.kind == ProblemKind::InconsistentOrientation; });
  if (reorient) {
    int conflict = -1;
    const auto flips = orientation_flips(out.mesh.F, edge_uses(out.mesh.F), &conflict);
    for (int f = 0; f < out.mesh.n_faces(); ++f)
      if (flips[f]) std::swap(out.mesh.F(f, 1), out.mesh.F(f, 2));
  }
  for (const MeshProblem& p : report.problems)
    if (!p.fatal && p.kind != ProblemKind::UnreferencedVertices) out.repairs.push_back(p.message);
  const bool unchanged = out.kept_faces.size() == static_cast<size_t>(mesh.n_faces()) && !reorient;
  out.report = unchanged ? report : validate(out.mesh);  // one validation of a clean mesh, not two
  return out;
}

}  // namespace uvbrush
