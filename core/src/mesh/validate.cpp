#include "uvbrush/mesh/validate.h"

#include <sstream>

#include <algorithm>
#include <array>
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

// Every face's three edge uses, sorted by (key, face): a counting sort by the smaller vertex, then
// a sort of each vertex's few uses (O(F) instead of a sort of all 3F; 1.38M faces: 4M uses).
// Vertex indices must be >= 0; the larger may be any int.
std::vector<EdgeUse> edge_uses(const Eigen::MatrixX3i& F) {
  const Eigen::Index nf = F.rows();
  int max_v = -1;
  for (Eigen::Index f = 0; f < nf; ++f)
    for (int k = 0; k < 3; ++k) max_v = std::max(max_v, F(f, k));
  std::vector<int> start(static_cast<size_t>(max_v) + 2, 0);
  for (Eigen::Index f = 0; f < nf; ++f)
    for (int k = 0; k < 3; ++k) ++start[static_cast<size_t>(std::min(F(f, k), F(f, (k + 1) % 3))) + 1];
  for (size_t v = 1; v < start.size(); ++v) start[v] += start[v - 1];
  std::vector<EdgeUse> uses(static_cast<size_t>(3 * nf));
  std::vector<int> put(start.begin(), start.end() - 1);
  for (Eigen::Index f = 0; f < nf; ++f)
    for (int k = 0; k < 3; ++k) {
      const auto a = static_cast<std::uint64_t>(F(f, k)), b = static_cast<std::uint64_t>(F(f, (k + 1) % 3));
      uses[static_cast<size_t>(put[static_cast<size_t>(std::min(a, b))]++)] = {std::min(a, b) << 32 | std::max(a, b), static_cast<int>(f), a < b};
    }
  auto less = [](const EdgeUse& x, const EdgeUse& y) { return x.key != y.key ? x.key < y.key : x.face < y.face; };
  for (size_t v = 0; v + 1 < start.size(); ++v)
    std::sort(uses.begin() + start[v], uses.begin() + start[v + 1], less);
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
  // At most one neighbour per edge, so three per face: (neighbour, same direction), in the order
  // of the sorted uses; -1 ends a face's list.
  std::vector<std::array<std::pair<int, bool>, 3>> adj(static_cast<size_t>(nf));
  for (auto& a : adj) a.fill({-1, false});
  std::vector<unsigned char> n_adj(static_cast<size_t>(nf), 0);
  for (size_t i = 0; i < uses.size();) {
    size_t j = i;
    while (j < uses.size() && uses[j].key == uses[i].key) ++j;
    if (j - i == 2) {
      const bool same = uses[i].forward == uses[i + 1].forward;
      const int f = uses[i].face, g = uses[i + 1].face;
      if (n_adj[static_cast<size_t>(f)] < 3) adj[static_cast<size_t>(f)][n_adj[static_cast<size_t>(f)]++] = {g, same};
      if (n_adj[static_cast<size_t>(g)] < 3) adj[static_cast<size_t>(g)][n_adj[static_cast<size_t>(g)]++] = {f, same};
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
      for (auto [g, same] : adj[static_cast<size_t>(f)]) {
        if (g < 0) break;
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

std::vector<int> vertex_components(const Eigen::MatrixX3i& F, int n_vertices) {
  std::vector<int> root(static_cast<size_t>(n_vertices));
  std::iota(root.begin(), root.end(), 0);
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    for (int k = 1; k < 3; ++k) {
      const int a = find(root, F(f, 0)), b = find(root, F(f, k));
      if (a != b) root[std::max(a, b)] = std::min(a, b);
    }
  for (int v = 0; v < n_vertices; ++v) root[v] = find(root, v);
  return root;
}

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
    add(ProblemKind::ZeroArea, false, n_zero,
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
  if (n_nm > 0) add(ProblemKind::NonManifoldEdge, false, n_nm, s(n_nm) + " non-manifold edge(s), first " + first_nm);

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
    add(ProblemKind::SeveralComponents, false, r.components,
        "mesh has " + s(r.components) + " connected components (one chart each)");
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
    add(ProblemKind::NonManifoldVertex, false, 1, msg);
  }
  return r;
}

namespace {

constexpr size_t kWhere = 16;  // ids a RepairRecord lists

std::string first_ids(const std::vector<int>& ids, const char* what) {
  return ids.empty() ? std::string() : std::string(", first ") + what + " " + s(ids.front());
}

void add_record(RepairResult& out, std::string kind, int count, std::vector<int> where, int added, std::string message) {
  if (where.size() > kWhere) where.resize(kWhere);
  out.repairs.push_back(message);
  out.records.push_back({std::move(kind), count, std::move(where), added, std::move(message)});
}

}  // namespace

RepairResult prepare_mesh(const TriMesh& mesh, const RepairOptions& options) {
  const MeshReport report = validate(mesh);
  // What no repair can fix comes first, whatever else the mesh has.
  for (const MeshProblem& p : report.problems)
    if (p.fatal) throw InvalidInput("mesh: " + p.message);
  auto refuse_unless = [&](bool allowed, ProblemKind k, const char* flag) {
    if (allowed) return;
    for (const MeshProblem& p : report.problems)
      if (p.kind == k) throw InvalidInput("mesh: " + p.message + " (the " + flag + " repair is off)");
  };
  refuse_unless(options.drop_degenerate, ProblemKind::ZeroArea, "drop-degenerate");
  refuse_unless(options.split_nonmanifold, ProblemKind::NonManifoldEdge, "split-non-manifold");
  refuse_unless(options.split_nonmanifold, ProblemKind::NonManifoldVertex, "split-non-manifold");

  RepairResult out;
  const int nv = mesh.n_vertices(), nf = mesh.n_faces();
  out.mesh.V = mesh.V;
  const bool clean = std::none_of(report.problems.begin(), report.problems.end(), [](const MeshProblem& p) {
    return p.kind != ProblemKind::UnreferencedVertices && p.kind != ProblemKind::SeveralComponents;
  });
  out.vertex_source.resize(static_cast<size_t>(nv));
  std::iota(out.vertex_source.begin(), out.vertex_source.end(), 0);
  if (clean) {  // the common case: nothing to repair, one validation
    out.mesh.F = mesh.F;
    out.kept_faces.resize(static_cast<size_t>(nf));
    std::iota(out.kept_faces.begin(), out.kept_faces.end(), 0);
    out.report = report;
    return out;
  }

  // 1. Faces dropped: a repeated vertex, zero area (scale-free, as validate()), a vertex set seen before.
  std::vector<int> repeated, zero, duplicate;
  {
    const Eigen::RowVector3d lo = mesh.V.colwise().minCoeff(), hi = mesh.V.colwise().maxCoeff();
    const double extent = (hi - lo).cwiseAbs().maxCoeff();
    const double unit = extent > 0 && std::isfinite(extent) ? 1 / extent : 1;
    std::vector<double> area(static_cast<size_t>(nf), 0);
    double sum = 0;
    int counted = 0;
    for (int f = 0; f < nf; ++f) {
      const auto t = mesh.F.row(f);
      if (t(0) == t(1) || t(1) == t(2) || t(0) == t(2)) continue;
      const Eigen::RowVector3d a = (mesh.V.row(t(0)) - lo) * unit, b = (mesh.V.row(t(1)) - lo) * unit,
                               c = (mesh.V.row(t(2)) - lo) * unit;
      area[f] = 0.5 * (b - a).cross(c - a).norm();
      sum += area[f], ++counted;
    }
    const double mean_area = counted ? sum / counted : 0;
    std::vector<std::pair<std::array<int, 3>, int>> sets;
    sets.reserve(static_cast<size_t>(nf));
    for (int f = 0; f < nf; ++f) {
      const auto t = mesh.F.row(f);
      if (t(0) == t(1) || t(1) == t(2) || t(0) == t(2)) {
        repeated.push_back(f);
      } else if (options.drop_degenerate && !(area[f] > 1e-14 * mean_area)) {
        zero.push_back(f);
      } else {
        std::array<int, 3> key{t(0), t(1), t(2)};
        std::sort(key.begin(), key.end());
        sets.push_back({key, f});
      }
    }
    std::sort(sets.begin(), sets.end());
    std::vector<char> dup(static_cast<size_t>(nf), 0);
    for (size_t i = 1; i < sets.size(); ++i)
      if (sets[i].first == sets[i - 1].first && options.drop_degenerate) dup[sets[i].second] = 1;
    for (int f = 0; f < nf; ++f)
      if (dup[f]) duplicate.push_back(f);
    std::vector<char> drop(static_cast<size_t>(nf), 0);
    for (const auto* list : {&repeated, &zero, &duplicate})
      for (int f : *list) drop[f] = 1;
    for (int f = 0; f < nf; ++f)
      if (!drop[f]) out.kept_faces.push_back(f);
  }
  if (out.kept_faces.empty()) throw InvalidInput("mesh: no face is left after dropping degenerate faces");
  if (!options.drop_degenerate) {  // a duplicate face is degenerate too: refused with the repair off
    std::vector<std::pair<std::array<int, 3>, int>> sets;
    for (int f : out.kept_faces) {
      std::array<int, 3> key{mesh.F(f, 0), mesh.F(f, 1), mesh.F(f, 2)};
      std::sort(key.begin(), key.end());
      sets.push_back({key, f});
    }
    std::sort(sets.begin(), sets.end());
    for (size_t i = 1; i < sets.size(); ++i)
      if (sets[i].first == sets[i - 1].first)
        throw InvalidInput("mesh: face " + s(sets[i].second) + " repeats the vertices of face " + s(sets[i - 1].second) +
                           " (the drop-degenerate repair is off)");
  }
  if (!repeated.empty())
    add_record(out, "repeated_vertex", static_cast<int>(repeated.size()), repeated, 0,
               s(static_cast<long long>(repeated.size())) + " face(s) repeat a vertex" + first_ids(repeated, "face") + " (dropped)");
  if (!zero.empty())
    add_record(out, "zero_area", static_cast<int>(zero.size()), zero, 0,
               s(static_cast<long long>(zero.size())) + " zero-area face(s) dropped" + first_ids(zero, "face"));
  if (!duplicate.empty())
    add_record(out, "duplicate_face", static_cast<int>(duplicate.size()), duplicate, 0,
               s(static_cast<long long>(duplicate.size())) + " duplicate face(s) dropped (the vertices of an earlier face)" +
                   first_ids(duplicate, "face"));
  TriMesh& m = out.mesh;
  m.F.resize(static_cast<Eigen::Index>(out.kept_faces.size()), 3);
  for (size_t i = 0; i < out.kept_faces.size(); ++i) m.F.row(static_cast<Eigen::Index>(i)) = mesh.F.row(out.kept_faces[i]);
  const int mf = m.n_faces();

  // 2. Manifold fans: corners (3 f + k) are joined across every edge with exactly two faces; the
  // corners of a vertex then fall into one class per fan, and each class after the first (the one
  // of the vertex's lowest corner) gets a copy of the vertex.
  {
    const auto uses = edge_uses(m.F);
    std::vector<int> nm_edges;  // input vertex of each non-manifold edge's smaller end, for `where`
    int n_nm = 0;
    std::string first_nm;
    std::vector<int> corner(3 * static_cast<size_t>(mf));
    std::iota(corner.begin(), corner.end(), 0);
    auto corner_of = [&](int f, int v) {
      for (int k = 0; k < 3; ++k)
        if (m.F(f, k) == v) return 3 * f + k;
      return -1;
    };
    for (size_t i = 0; i < uses.size();) {
      size_t j = i;
      while (j < uses.size() && uses[j].key == uses[i].key) ++j;
      const int a = static_cast<int>(uses[i].key >> 32), b = static_cast<int>(uses[i].key & 0xffffffffu);
      if (j - i == 2) {
        const int f = uses[i].face, g = uses[i + 1].face;
        for (int v : {a, b}) {
          const int x = find(corner, corner_of(f, v)), y = find(corner, corner_of(g, v));
          if (x != y) corner[std::max(x, y)] = std::min(x, y);
        }
      } else if (j - i > 2) {
        if (n_nm == 0)
          first_nm = "edge (" + s(a) + ", " + s(b) + ") with " + s(static_cast<long long>(j - i)) + " faces";
        ++n_nm;
        nm_edges.push_back(a);
      }
      i = j;
    }
    // first class seen per vertex keeps it (corners in index order, so the lowest face's fan)
    std::vector<int> class_vertex(3 * static_cast<size_t>(mf), -1);
    std::vector<char> has_class(static_cast<size_t>(nv), 0);
    std::vector<int> split_vertices;
    std::vector<Eigen::RowVector3d> added;
    for (int c = 0; c < 3 * mf; ++c) {
      const int root = find(corner, c), v = m.F(c / 3, c % 3);
      if (class_vertex[root] < 0) {
        if (!has_class[v]) {
          has_class[v] = 1;
          class_vertex[root] = v;
        } else {
          class_vertex[root] = nv + static_cast<int>(added.size());
          added.push_back(mesh.V.row(v));
          out.vertex_source.push_back(v);
          if (split_vertices.empty() || split_vertices.back() != v) split_vertices.push_back(v);
        }
      }
      m.F(c / 3, c % 3) = class_vertex[root];
    }
    if (!added.empty() && !options.split_nonmanifold)
      throw InvalidInput("mesh: vertex " + s(split_vertices.front()) + " has several fans (non-manifold) and the split-non-manifold repair is off");
    if (!added.empty()) {
      m.V.conservativeResize(nv + static_cast<Eigen::Index>(added.size()), 3);
      for (size_t i = 0; i < added.size(); ++i) m.V.row(nv + static_cast<Eigen::Index>(i)) = added[i];
      std::sort(split_vertices.begin(), split_vertices.end());
      split_vertices.erase(std::unique(split_vertices.begin(), split_vertices.end()), split_vertices.end());
      if (n_nm > 0)
        add_record(out, "non_manifold_edge", n_nm, split_vertices, static_cast<int>(added.size()),
                   s(n_nm) + " non-manifold edge(s) split into manifold fans, first " + first_nm + "; " +
                       s(static_cast<long long>(split_vertices.size())) + " vertex(es) split into " +
                       s(static_cast<long long>(added.size())) + " appended cop(ies), first vertex " + s(split_vertices.front()));
      else
        add_record(out, "non_manifold_vertex", static_cast<int>(split_vertices.size()), split_vertices,
                   static_cast<int>(added.size()),
                   s(static_cast<long long>(split_vertices.size())) + " bow-tie vertex(es) split into one vertex per fan (" +
                       s(static_cast<long long>(added.size())) + " appended cop(ies)), first vertex " + s(split_vertices.front()));
    }
  }

  // 3. One orientation per component (its first face's).
  {
    int conflict = -1;
    const auto flips = orientation_flips(m.F, edge_uses(m.F), &conflict);
    if (flips.empty()) {
      // name the part: its faces are those reached from the conflict over shared vertices
      throw InvalidInput("mesh: a part is not orientable (a Moebius-like strip), conflict at face " +
                         s(out.kept_faces[static_cast<size_t>(conflict)]) + ": split or remove that part");
    }
    // per component, the orientation most faces have (flipping the minority; face 0's rule would
    // turn a surface inside out when its first face is the odd one)
    std::vector<char> fl = flips;
    {
      const std::vector<int> comp = vertex_components(m.F, m.n_vertices());
      std::vector<int> balance(static_cast<size_t>(m.n_vertices()), 0);  // flipped minus kept, per component
      for (int f = 0; f < mf; ++f) balance[comp[m.F(f, 0)]] += fl[f] ? 1 : -1;
      for (int f = 0; f < mf; ++f)
        if (balance[comp[m.F(f, 0)]] > 0) fl[f] = !fl[f];
    }
    if (!options.reorient && std::find(fl.begin(), fl.end(), 1) != fl.end())
      throw InvalidInput("mesh: inconsistent orientation: face " + s(out.kept_faces[static_cast<size_t>(std::find(fl.begin(), fl.end(), 1) - fl.begin())]) +
                         " disagrees with its neighbours (the reorient repair is off)");
    std::vector<int> reversed;
    for (int f = 0; f < mf; ++f)
      if (fl[f]) {
        std::swap(m.F(f, 1), m.F(f, 2));
        reversed.push_back(out.kept_faces[f]);
      }
    if (!reversed.empty())
      add_record(out, "orientation", static_cast<int>(reversed.size()), reversed, 0,
                 "inconsistent orientation: " + s(static_cast<long long>(reversed.size())) +
                     " face(s) reversed (repaired), first face " + s(reversed.front()));
  }
  out.report = validate(m);
  for (const MeshProblem& p : out.report.problems)  // a repair that left something behind is a bug; say it plainly
    if (p.kind == ProblemKind::NonManifoldEdge || p.kind == ProblemKind::NonManifoldVertex)
      throw InvalidInput("mesh: " + p.message + " (left after the repairs)");
  return out;
}

}  // namespace uvbrush
