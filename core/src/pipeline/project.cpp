#include "uvbrush/pipeline/project.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <chrono>
#include <mutex>
#include <numeric>
#include <optional>
#include <tuple>
#include <iterator>
#include <fstream>
#include <sstream>
#include <utility>

#include "cut/cut_internal.h"
#include "uvbrush/metrics/stretch_metrics.h"
#include "uvbrush/param/pack.h"
#include "uvbrush/errors.h"
#include "uvbrush/mesh/connectivity.h"

namespace uvbrush {
namespace {

double ms_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

// Every R_a face of the sets: `adjust` and the groups' faces (the JSON reader merges them; the
// C++ and Python callers may not).
std::vector<int> all_adjust(const RegionSets& s) {
  std::vector<int> a = s.adjust;
  for (const AdjustGroup& g : s.groups) a.insert(a.end(), g.faces.begin(), g.faces.end());
  return a;
}

int count_both(const RegionSets& s) {
  std::vector<int> a = all_adjust(s), f = s.fixed, both;
  std::sort(a.begin(), a.end());
  std::sort(f.begin(), f.end());
  a.erase(std::unique(a.begin(), a.end()), a.end());
  f.erase(std::unique(f.begin(), f.end()), f.end());
  std::set_intersection(a.begin(), a.end(), f.begin(), f.end(), std::back_inserter(both));
  return static_cast<int>(both.size());
}

bool same_cut_options(const CutOptions& a, const CutOptions& b) {
  return a.seed_face == b.seed_face && a.initial == b.initial && a.loop_bases == b.loop_bases && a.homology_bases == b.homology_bases && a.tighten_steps == b.tighten_steps && a.avoid_soft == b.avoid_soft && a.augment == b.augment && a.max_augment == b.max_augment && a.avoid_edges == b.avoid_edges && a.seams == b.seams &&
         a.circle_rounds == b.circle_rounds && a.screen_margin == b.screen_margin && a.candidates == b.candidates &&
         a.coarse_above == b.coarse_above && a.coarse_faces == b.coarse_faces &&
         a.stretch.start == b.stretch.start && a.stretch.eta == b.stretch.eta && a.stretch.damping == b.stretch.damping &&
         a.stretch.damping_min_gain == b.stretch.damping_min_gain &&
         a.stretch.relative_tolerance == b.stretch.relative_tolerance && a.stretch.backend == b.stretch.backend;
}

// Replays the vertex insertion that made `map_mesh` from `input`: each inserted vertex (in order)
// is the exact midpoint of an edge between two earlier vertices, split as the pipeline splits it.
// Returns the face parents, or an empty vector when the replay does not give `map_mesh` exactly.
// Replays vertex insertion (R4 chord splits append edge midpoints) on `input` for a map's mesh:
// the mesh it gives (exact positions) and each face's input face, or an empty parent list when the
// map's appended vertices are not midpoints of edges (positions compared within `tol`).
std::vector<int> replay_insertion(const TriMesh& input, const TriMesh& map_mesh, double tol, TriMesh* out) {
  TriMesh cur = input;
  std::vector<int> parent(input.n_faces());
  std::iota(parent.begin(), parent.end(), 0);
  const int nv = input.n_vertices();
  std::vector<std::vector<int>> ring(map_mesh.n_vertices());
  for (int f = 0; f < map_mesh.n_faces(); ++f)
    for (int k = 0; k < 3; ++k)
      for (int j = 1; j < 3; ++j) ring[map_mesh.F(f, k)].push_back(map_mesh.F(f, (k + j) % 3));
  for (int v = nv; v < map_mesh.n_vertices(); ++v) {
    std::vector<int>& r = ring[v];
    std::sort(r.begin(), r.end());
    r.erase(std::unique(r.begin(), r.end()), r.end());
    // The split edge: two earlier vertices with v's position as their midpoint that are an edge of
    // the mesh so far (a parallelogram's two diagonals share their midpoint).
    auto is_edge = [&](int x, int y) {
      for (int f = 0; f < cur.n_faces(); ++f)
        for (int k = 0; k < 3; ++k)
          if ((cur.F(f, k) == x && cur.F(f, (k + 1) % 3) == y) || (cur.F(f, k) == y && cur.F(f, (k + 1) % 3) == x)) return true;
      return false;
    };
    int a = -1, b = -1;
    for (size_t i = 0; i < r.size() && a < 0; ++i)
      for (size_t j = i + 1; j < r.size() && a < 0; ++j)
        if (r[i] < v && r[j] < v &&
            (Eigen::RowVector3d(0.5 * (cur.V.row(r[i]) + cur.V.row(r[j]))) - map_mesh.V.row(v)).cwiseAbs().maxCoeff() <= tol &&
            is_edge(r[i], r[j]))
          a = r[i], b = r[j];
    if (a < 0) return {};
    detail::split_edge(cur, parent, a, b);
  }
  if (cur.n_faces() != map_mesh.n_faces() || cur.n_vertices() != map_mesh.n_vertices()) return {};
  *out = std::move(cur);
  return parent;
}

// A map's mesh and UVs as read back from a file, in the project's terms: rows after the mesh's
// vertices that no face uses dropped (a glTF / PLY writer's per-UV copies, welded on reading),
// positions within `tol` of the mesh's (glTF stores float32), the faces in any order and rotation
// (an OBJ written run by run). Gives the exact mesh, UVs on its faces and the face parents.
struct AdoptedMesh {
  TriMesh mesh;
  UvMap uv;
  std::vector<int> parent;
};

std::optional<AdoptedMesh> adopt_mesh(const TriMesh& m, const TriMesh& map_mesh, const UvMap& uv, std::string* why) {
  const int nv = m.n_vertices(), nf = m.n_faces();
  const int mv = map_mesh.n_vertices(), mf = map_mesh.n_faces();
  if (uv.F_uv.rows() != mf || (mf > 0 && (map_mesh.F.minCoeff() < 0 || map_mesh.F.maxCoeff() >= mv ||
                                          uv.F_uv.minCoeff() < 0 || uv.F_uv.maxCoeff() >= uv.uv.rows()))) {
    *why = "its face or UV indices are out of range";
    return std::nullopt;
  }
  // drop unreferenced rows after the mesh's vertices
  std::vector<char> used(static_cast<size_t>(mv), 0);
  for (int f = 0; f < mf; ++f)
    for (int k = 0; k < 3; ++k) used[map_mesh.F(f, k)] = 1;
  std::vector<int> row(static_cast<size_t>(mv), -1);
  int kept = 0;
  for (int v = 0; v < mv; ++v)
    if (v < nv || used[v]) row[v] = kept++;
  TriMesh mm;
  mm.V.resize(kept, 3);
  for (int v = 0; v < mv; ++v)
    if (row[v] >= 0) mm.V.row(row[v]) = map_mesh.V.row(v);
  mm.F.resize(mf, 3);
  for (int f = 0; f < mf; ++f)
    for (int k = 0; k < 3; ++k) mm.F(f, k) = row[map_mesh.F(f, k)];
  if (kept < nv || mf < nf) {
    *why = "it has " + std::to_string(mv) + " vertices and " + std::to_string(mf) + " faces, this mesh " + std::to_string(nv) +
           " and " + std::to_string(nf);
    return std::nullopt;
  }
  const double extent = nv > 0 ? (m.V.colwise().maxCoeff() - m.V.colwise().minCoeff()).norm() : 0;
  const double tol = 1e-6 * extent;  // float32 positions (glTF) are within 6e-8 of the extent
  if (!((mm.V.topRows(nv) - m.V).cwiseAbs().maxCoeff() <= tol)) {
    *why = "the first " + std::to_string(nv) + " vertices differ";
    return std::nullopt;
  }
  AdoptedMesh out;
  out.parent = replay_insertion(m, mm, tol, &out.mesh);
  if (out.parent.empty()) {
    *why = "its faces are not this mesh's split at the midpoints of its appended vertices";
    return std::nullopt;
  }
  // match the map's faces to the replayed ones (each a rotation of one replayed face)
  auto key = [](int a, int b, int c) {
    const int r = a <= b && a <= c ? 0 : b <= c ? 1 : 2;  // the rotation that puts the smallest first
    const std::array<int, 3> t{a, b, c};
    return std::make_pair(std::array<int, 3>{t[r], t[(r + 1) % 3], t[(r + 2) % 3]}, r);
  };
  // Both face lists sorted by key and matched in order (sorting: a map of 1.38M faces took
  // seconds in std::map).
  struct Keyed {
    std::array<int, 3> k;
    int face, rotation;
  };
  auto keyed = [&](const Eigen::MatrixX3i& F) {
    std::vector<Keyed> v(static_cast<size_t>(F.rows()));
    for (int f = 0; f < F.rows(); ++f) {
      const auto [k, r] = key(F(f, 0), F(f, 1), F(f, 2));
      v[static_cast<size_t>(f)] = {k, f, r};
    }
    std::sort(v.begin(), v.end(), [](const Keyed& a, const Keyed& b) { return a.k < b.k; });
    return v;
  };
  const std::vector<Keyed> theirs = keyed(mm.F), ours = keyed(out.mesh.F);
  out.uv.uv = uv.uv;
  out.uv.F_uv.resize(mf, 3);
  for (size_t i = 0; i < ours.size(); ++i) {
    if (i >= theirs.size() || theirs[i].k != ours[i].k) {
      *why = "its faces are not this mesh's split at the midpoints of its appended vertices";
      return std::nullopt;
    }
    const int f = ours[i].face, r = ours[i].rotation, g = theirs[i].face, rg = theirs[i].rotation;
    // corner j of replayed face f is corner (j - r + rg) of map face g
    for (int j = 0; j < 3; ++j) out.uv.F_uv(f, j) = uv.F_uv(g, ((j - r + rg) % 3 + 3) % 3);
  }
  // UVs stored as float32 (glTF) sit up to 6e-8 off the square's perimeter: the chart's boundary
  // UVs within 1e-6 of a side go onto it (interior UVs are left as they are)
  std::vector<std::pair<int, int>> uv_edges;
  uv_edges.reserve(3 * static_cast<size_t>(mf));
  for (int f = 0; f < mf; ++f)
    for (int k = 0; k < 3; ++k) {
      const int a = out.uv.F_uv(f, k), b = out.uv.F_uv(f, (k + 1) % 3);
      uv_edges.emplace_back(std::min(a, b), std::max(a, b));
    }
  std::sort(uv_edges.begin(), uv_edges.end());
  for (size_t i = 0, j = 0; i < uv_edges.size(); i = j) {
    for (j = i + 1; j < uv_edges.size() && uv_edges[j] == uv_edges[i];) ++j;
    if (j - i != 1) continue;  // an edge of two UV triangles is inside the chart
    const auto& e = uv_edges[i];
    for (int t : {e.first, e.second})
        for (int c = 0; c < 2; ++c) {
          double& x = out.uv.uv(t, c);
          if (std::abs(x) <= 1e-6) x = 0;
          else if (std::abs(x - 1) <= 1e-6) x = 1;
        }
  }
  return out;
}

constexpr size_t kMaxGroups = 256;  ///< named R_a groups in one selection

// MemAvailable of /proc/meminfo in bytes; 0 when unknown.
double available_memory_bytes() {
  std::ifstream in("/proc/meminfo");
  std::string key;
  double kb = 0;
  std::string unit;
  while (in >> key >> kb >> unit)
    if (key == "MemAvailable:") return kb * 1024;
  return 0;
}

// Peak memory of a remesh grows with n^2: measured on fandisk, 1230 bytes per sample with the
// distances and 615 without (n = 1025: 1.31 / 0.64 GB; 2049: 5.16 / 2.58 GB). A size that cannot
// fit is refused before any of it is spent (n = 5000 was killed by the kernel at 23.6 GB). Host
// memory only: a container's limit or processes running beside this one are not seen.
void check_remesh_memory(const RemeshOptions& o) {
  const double need = (o.evaluate ? 1300.0 : 650.0) * o.grid * o.grid, have = available_memory_bytes();
  if (have > 0 && need > have) {
    std::ostringstream m;
    m.setf(std::ios::fixed);
    m.precision(1);
    m << "remesh: grid " << o.grid << " needs about " << need / 1e9 << " GB of memory"
      << (o.evaluate ? " (half of it for the Hausdorff distance)" : "") << ", more than the " << have / 1e9 << " GB available";
    throw InvalidInput(m.str());
  }
}

// A bound or value as a user typed it: whole numbers in full (a grid's 4194304, not 4.1943e+06).
std::string number_text(double x) {
  std::ostringstream m;
  if (std::isfinite(x) && x == std::floor(x) && std::abs(x) < 1e15) m << static_cast<long long>(x);
  else m << x;
  return m.str();
}

void in_range(double v, double lo, double hi, const std::string& name, const char* also = "") {
  if (!(v >= lo && v <= hi)) {
    std::ostringstream m;
    if (std::isnan(v)) m << name << ": not a number (expected [" << number_text(lo) << ", " << number_text(hi) << "]" << also << ")";
    else m << name << ": " << number_text(v) << " is outside [" << number_text(lo) << ", " << number_text(hi) << "]" << also;
    throw InvalidOption(m.str());
  }
}

}  // namespace

void check_options(const ParamOptions& o) {
  in_range(o.grid, kMinGrid, 4194305, "grid");
  in_range(o.stretch.max_iterations, 0, 10000, "max_iterations");
  in_range(o.stretch.eta, 1e-6, 1, "eta");
  in_range(o.stretch.damping_min_gain, 0, 1, "damping_min_gain");
  in_range(o.stretch.relative_tolerance, 0, 1, "relative_tolerance");
  in_range(o.stretch.polish_steps, 0, 100, "polish_steps");
  in_range(o.corner_candidates, 1, 64, "corner_candidates");
  in_range(o.cut.max_augment, 0, 10000, "max_augment");
  in_range(o.cut.loop_bases, 1, 64, "loop_bases");
  in_range(o.cut.homology_bases, 0, 256, "homology_bases");
  in_range(o.cut.tighten_steps, 0, 100000, "tighten_steps");
  if (o.cut.avoid_soft != 0) in_range(o.cut.avoid_soft, 1, 1e6, "avoid_soft");  // below 1 would draw the cut onto them
  in_range(o.cut.circle_rounds, 0, 100, "augment_rounds");
  in_range(o.cut.augment, -1, 1, "augment");
  in_range(o.cut.coarse_above, -1, 2147483647.0, "coarse_above");
  in_range(o.cut.coarse_faces, 1000, 2147483647.0, "coarse_faces");
  in_range(o.cut.seed_face, 0, 2147483647.0, "seed_face");
  in_range(o.pack.texture_size, 16, 65536, "texture_size");
  in_range(o.pack.gutter_texels, 0, 64, "gutter");
}

void check_options(const AssistOptions& o) {
  in_range(o.strength, 1e-6, 1e6, "strength");
  in_range(o.descent.max_sweeps, 0, 100000, "sweeps");
  in_range(o.descent.global_steps, 0, 100000, "global_steps");
  in_range(o.descent.max_evaluations, 1, 1000, "max_evaluations");
  in_range(o.spring.eta, 1e-3, 1, "spring_eta");
  in_range(o.spring.max_iterations, 1, 1000, "spring_iterations");
  if (o.adjust_ratio != 0) in_range(o.adjust_ratio, 1.01, 100, "adjust_ratio", " (or 0: no target)");
  in_range(o.ratio_tolerance, 1e-3, 0.5, "ratio_tolerance");
  in_range(o.ratio_solves, 1, 50, "ratio_solves");
}

void check_options(const RemeshOptions& o) {
  in_range(o.grid, kMinGrid, kMaxGrid, "grid");
  check_options(o.hausdorff);
}

void check_options(const HausdorffOptions& o) {
  in_range(static_cast<double>(o.samples), 0, 1e8, "samples");
  in_range(static_cast<double>(o.max_samples), 1, 1e8, "max_samples");
  in_range(o.refine_faces, 0, 1 << 16, "refine_faces");
  in_range(o.refine_samples, 1, 1 << 16, "refine_samples");
  in_range(static_cast<double>(o.refine_faces) * o.refine_samples, 0, 1 << 24, "refine_faces x refine_samples");  // 16M points held at once
}

void check_options(const PipelineOptions& o) {
  check_options(o.map);
  check_options(o.assist);
  check_options(o.remesh);
  if (o.grids.empty()) throw InvalidOption("grids: at least one size is needed");
  for (int n : o.grids) in_range(n, kMinGrid, kMaxGrid, "grids");
}

MapSlot parse_map_slot(const std::string& s) {
  if (s == "initial") return MapSlot::Initial;
  if (s == "descent") return MapSlot::Descent;
  if (s == "spring") return MapSlot::Spring;
  if (s == "preview") return MapSlot::Preview;
  throw InvalidInput("map: unknown '" + s + "' (expected initial, descent, spring or preview)");
}

const char* to_string(MapSlot s) {
  switch (s) {
    case MapSlot::Initial: return "initial";
    case MapSlot::Descent: return "descent";
    case MapSlot::Spring: return "spring";
    case MapSlot::Preview: return "preview";
  }
  return "?";
}

MapSlot slot_of(AssistSolver s) { return s == AssistSolver::Descent ? MapSlot::Descent : MapSlot::Spring; }

struct Project::Impl {
  TriMesh input;
  RepairResult prepared;
  std::vector<int> prepared_of_input;  // -1: dropped by a repair
  std::optional<int> genus;
  double prepare_ms = 0;  // validation + repairs in the constructor; reported by the first map()

  // A mesh with several parts (components after the repairs): one sub-project per part, mapped
  // one by one and packed into an atlas. Empty for one part.
  struct Part {
    std::vector<int> faces;     // faces of the repaired mesh, ascending (= the sub-project's faces)
    std::vector<int> vertices;  // its vertices of the repaired mesh, ascending (= the sub-project's)
    std::unique_ptr<Project> project;
  };
  std::vector<Part> parts;
  std::vector<std::shared_ptr<const ParamResult>> part_maps;  // of the published atlas, per part
  std::vector<int> local_vertex;  // repaired-mesh vertex -> its index in its part (-1: unreferenced)
  void make_parts();
  std::shared_ptr<const ParamResult> map_parts(const ParamOptions& o, std::vector<std::string>* warnings);
  // The atlas of the parts' maps, chart p placed at offset[p] + scale[p] (uv - boxes[p].lo).
  std::shared_ptr<ParamResult> combine_parts(const std::vector<std::shared_ptr<const ParamResult>>& maps,
                                             const std::vector<ChartToPack>& boxes, const std::vector<Eigen::Vector2d>& offset,
                                             const std::vector<double>& scale) const;
  std::shared_ptr<const ParamResult> adopt_parts(const TriMesh& map_mesh, const UvMap& uv);
  std::shared_ptr<const RemeshReport> remesh_parts(Project& self, MapSlot slot, const RemeshOptions& o, const RegionSets& sets);
  std::string part_name(int p) const {
    return "part " + std::to_string(p) + " (" + std::to_string(parts[p].faces.size()) + " faces, first face " +
           std::to_string(prepared.kept_faces[parts[p].faces[0]]) + ")";
  }
  void require_one_part(const char* what) const {
    if (parts.empty()) return;
    throw InvalidInput(std::string("project: the mesh has ") + std::to_string(parts.size()) + " parts, each mapped to its own chart; " +
                       what + " works on a one-part mesh so far (split the parts, e.g. one file per part)");
  }

  // Caches (private; STYLE.md 9).
  std::shared_ptr<const CutResult> cut;
  CutOptions cut_options;
  // The seam-avoidance decision of map() (genus >= 1, see there) for the cut options it was
  // asked with: what ran instead and the warning, so an equal request reuses it.
  struct AvoidChoice {
    CutOptions requested;
    bool plain = false;  // avoidance dropped
    double soft = 0;     // else the avoid_soft that ran
    std::string warning;
  };
  std::optional<AvoidChoice> avoid_choice;
  std::optional<CutOptions> requested_cut;  // of the last map(); none for an adopted map
  std::shared_ptr<PreparedConvexMap> cut_solver;  // the cut's analysed system, until a map used it
  std::unique_ptr<Connectivity> preview_conn;
  std::unique_ptr<Connectivity> preview_map_conn;  // of the initial map's mesh (face weights), built once per map
  std::unique_ptr<SpringReparameterizer> preview_spring;
  std::vector<int> preview_fixed;  // the R_f wedges preview_spring constrains
  bool weights_recovered = true;

  mutable std::mutex mutex;  // guards the published results below
  std::shared_ptr<const ParamResult> initial;
  std::map<MapSlot, std::shared_ptr<const AssistResult>> assisted;
  std::map<MapSlot, std::shared_ptr<const RemeshReport>> remeshes;
  std::vector<std::string> warnings;

  void publish_initial(std::shared_ptr<const ParamResult> r, std::vector<std::string> w) {
    std::lock_guard lock(mutex);
    initial = std::move(r);
    assisted.clear();
    remeshes.clear();
    warnings = std::move(w);
  }
  // One re-solve per stroke: the first step of eq. 3.6 gives most of the density (fandisk creases:
  // 2.35 of the converged 2.68) at a third of the cost; the spring solver of assist() iterates.
  static SpringOptions preview_options() {  // one re-solve per stroke
    SpringOptions so;
    so.max_iterations = 1;
    return so;
  }
  void make_preview_spring(const ParamResult& init, std::vector<int> fixed) {
    const SpringOptions so = preview_options();
    preview_spring = std::make_unique<SpringReparameterizer>(init.disk.mesh, *preview_conn, init.disk.loop, init.weights,
                                                             init.disk_uv, so, fixed);
    preview_fixed = std::move(fixed);
  }
  std::shared_ptr<const ParamResult> require_initial() const {
    std::lock_guard lock(mutex);
    if (!initial) throw InvalidInput("project: no initial map yet (compute the map first)");
    return initial;
  }
  // Spring constants of an adopted map are recovered when a spring solver first needs them.
  std::shared_ptr<const ParamResult> initial_with_weights() {
    auto p = require_initial();
    if (weights_recovered) return p;
    auto copy = std::make_shared<ParamResult>(*p);
    const std::string w = detail::recover_spring_weights(*copy);
    weights_recovered = true;
    std::lock_guard lock(mutex);
    if (!w.empty()) warnings.push_back(w);
    initial = copy;
    return copy;
  }
};

Project::Project(TriMesh input, const RepairOptions& repairs) : impl_(std::make_unique<Impl>()) {
  const auto t0 = std::chrono::steady_clock::now();
  impl_->input = std::move(input);
  impl_->prepared = prepare_mesh(impl_->input, repairs);
  impl_->prepare_ms = ms_since(t0);
  impl_->prepared_of_input.assign(impl_->input.n_faces(), -1);
  for (size_t i = 0; i < impl_->prepared.kept_faces.size(); ++i)
    impl_->prepared_of_input[impl_->prepared.kept_faces[i]] = static_cast<int>(i);
  impl_->genus = impl_->prepared.report.genus;
  if (impl_->prepared.report.components > 1) impl_->make_parts();
}

void Project::Impl::make_parts() {
  const TriMesh& m = prepared.mesh;
  const int nv = m.n_vertices(), nf = m.n_faces();
  const std::vector<int> root = vertex_components(m.F, nv);
  auto find = [&](int x) { return root[x]; };
  std::vector<int> part_of_root(static_cast<size_t>(nv), -1);
  for (int f = 0; f < nf; ++f) {  // parts in the order of their first face
    int& p = part_of_root[find(m.F(f, 0))];
    if (p < 0) {
      p = static_cast<int>(parts.size());
      parts.emplace_back();
    }
    parts[p].faces.push_back(f);
  }
  local_vertex.assign(static_cast<size_t>(nv), -1);
  std::vector<int> part_of_vertex(static_cast<size_t>(nv), -1);
  for (int f = 0; f < nf; ++f)
    for (int k = 0; k < 3; ++k) part_of_vertex[m.F(f, k)] = part_of_root[find(m.F(f, 0))];
  for (int v = 0; v < nv; ++v)
    if (part_of_vertex[v] >= 0) {
      Part& part = parts[part_of_vertex[v]];
      local_vertex[v] = static_cast<int>(part.vertices.size());
      part.vertices.push_back(v);
    }
  for (size_t p = 0; p < parts.size(); ++p) {
    Part& part = parts[p];
    TriMesh sub;
    sub.V.resize(static_cast<Eigen::Index>(part.vertices.size()), 3);
    for (size_t i = 0; i < part.vertices.size(); ++i) sub.V.row(static_cast<Eigen::Index>(i)) = m.V.row(part.vertices[i]);
    sub.F.resize(static_cast<Eigen::Index>(part.faces.size()), 3);
    for (size_t i = 0; i < part.faces.size(); ++i)
      for (int k = 0; k < 3; ++k) sub.F(static_cast<Eigen::Index>(i), k) = local_vertex[m.F(part.faces[i], k)];
    // A part of the repaired mesh is repaired already: its project takes it as it is (validating
    // it again could judge a sliver against the part's own mean area and drop it).
    Project sub_project;
    Impl& si = *sub_project.impl_;
    si.input = sub;
    si.prepared.mesh = std::move(sub);
    si.prepared.kept_faces.resize(part.faces.size());
    std::iota(si.prepared.kept_faces.begin(), si.prepared.kept_faces.end(), 0);
    si.prepared.vertex_source.resize(part.vertices.size());
    std::iota(si.prepared.vertex_source.begin(), si.prepared.vertex_source.end(), 0);
    si.prepared.report = validate(si.prepared.mesh);
    si.prepared_of_input = si.prepared.kept_faces;
    si.genus = si.prepared.report.genus;
    part.project = std::make_unique<Project>(std::move(sub_project));
  }
}

std::shared_ptr<const ParamResult> Project::Impl::map_parts(const ParamOptions& o, std::vector<std::string>* warnings) {
  // The parts' projects take their new maps one by one: until the atlas of all of them is
  // published, there is no initial map (a failure or a cancellation leaves none, not a stale one).
  publish_initial(nullptr, {});
  const TriMesh& m = prepared.mesh;
  const int n_parts = static_cast<int>(parts.size());
  std::vector<int> part_of_vertex(static_cast<size_t>(m.n_vertices()), -1);
  for (int p = 0; p < n_parts; ++p)
    for (int v : parts[p].vertices) part_of_vertex[v] = p;
  // vertex pairs (seams, avoided edges) go to the part of their vertices
  auto split_pairs = [&](const std::vector<std::array<int, 2>>& pairs, const char* what) {
    std::vector<std::vector<std::array<int, 2>>> out(static_cast<size_t>(n_parts));
    for (const auto& [a, b] : pairs) {
      const int pa = a >= 0 && a < m.n_vertices() ? part_of_vertex[a] : -1, pb = b >= 0 && b < m.n_vertices() ? part_of_vertex[b] : -1;
      if (pa < 0 || pa != pb)
        throw InvalidInput(std::string(what) + ": vertex pair (" + std::to_string(a) + ", " + std::to_string(b) + ") " +
                           (pa < 0 || pb < 0 ? "has a vertex of no face" : "joins two parts of the mesh"));
      out[pa].push_back({local_vertex[a], local_vertex[b]});
    }
    return out;
  };
  const auto seams = split_pairs(o.cut.seams, "seams");
  const auto avoid = split_pairs(o.cut.avoid_edges, "avoid_edges");
  std::vector<std::shared_ptr<const ParamResult>> maps(static_cast<size_t>(n_parts));
  int circle_count = 0;
  int* circle_charts = &circle_count;
  std::string first_circle;
  std::vector<ChartToPack> boxes(static_cast<size_t>(n_parts));
  double total_3d = 0;
  for (int p = 0; p < n_parts; ++p) {
    ParamOptions po = o;
    po.cut.seams = seams[p];
    po.cut.avoid_edges = avoid[p];
    if (o.on_progress)
      po.on_progress = [&o, p, n_parts](const std::string& stage, double x) {
        o.on_progress("part " + std::to_string(p + 1) + "/" + std::to_string(n_parts) + " " + stage, (p + x) / n_parts);
      };
    // A part the square cannot take (a lone triangle, a few faces whose every corner placement
    // folds, a small closed part whose cut-nodes cannot hold the corners) is an atlas chart on the
    // circle: the atlas packs boxes, either domain fits.
    std::string square_failure;
    for (int attempt = 0; !maps[p]; ++attempt) {
      try {
        maps[p] = parts[p].project->map(po);
      } catch (const InvalidOption&) {
        throw;
      } catch (const InvalidInput& e) {
        if (attempt == 0 && po.domain == Domain::Square) square_failure = e.what();
        else throw InvalidInput(part_name(p) + ": " + e.what(), e.hint);
      } catch (const SolverFailure& e) {
        if (attempt == 0 && po.domain == Domain::Square) square_failure = e.what();
        else throw SolverFailure(part_name(p) + ": " + e.what(), e.hint);
      }
      if (!maps[p]) po.domain = Domain::Circle;
    }
    // The square's constraints (corners on cut-nodes, mates of equal length) serve a geometry
    // image, not an atlas chart: a part they distort badly (a small part with many holes: truck's
    // rims, 14 loops on 145 faces, L2 2e4 on the square, 43 on the circle) takes the circle's map
    // when that stretches less.
    constexpr double kAtlasCircleCheck = 2.0;
    if (square_failure.empty() && po.domain == Domain::Square && !(maps[p]->metrics.l2_stretch <= kAtlasCircleCheck)) {
      ParamOptions circle = po;
      circle.domain = Domain::Circle;
      try {
        auto square = maps[p];
        Project trial = parts[p].project->unmapped_copy();  // the part's project keeps the square map
        auto on_circle = trial.map(circle);
        if (on_circle->metrics.l2_stretch < square->metrics.l2_stretch) {
          maps[p] = parts[p].project->map(circle);  // rarely: the part's project takes the circle map
          ++*circle_charts;
          if (first_circle.empty()) {
            std::ostringstream why;
            why << part_name(p) << " (L2 " << on_circle->metrics.l2_stretch << " against " << square->metrics.l2_stretch << " on the square)";
            first_circle = why.str();
          }
        }
      } catch (const InvalidOption&) {
        throw;
      } catch (const InvalidInput&) {
      } catch (const SolverFailure&) {
      }
    }
    if (!square_failure.empty()) {
      ++*circle_charts;
      if (first_circle.empty()) first_circle = part_name(p) + " (" + square_failure + ")";
    }
    for (const std::string& w : parts[p].project->warnings()) warnings->push_back(part_name(p) + ": " + w);
    const ParamResult& r = *maps[p];
    ChartToPack& box = boxes[p];
    box.lo = r.uv.uv.colwise().minCoeff().transpose();
    box.hi = r.uv.uv.colwise().maxCoeff().transpose();
    const FaceStretch fs = face_stretch(r.mesh, r.uv);
    box.area_3d = fs.area_3d.sum();
    box.area_uv = fs.area_uv.cwiseAbs().sum();
    total_3d += box.area_3d;
  }
  if (circle_count > 0)
    warnings->push_back(std::to_string(circle_count) + " part(s) mapped on the circle, where the square could not take them or stretched them more; first " +
                        first_circle);
  const PackResult pack = pack_charts(boxes, o.pack);
  auto out = combine_parts(maps, boxes, pack.offset, pack.scale);
  part_maps = maps;
  out->packing_efficiency = pack.efficiency;
  out->options = without_callbacks(o);
  return out;
}

std::shared_ptr<ParamResult> Project::Impl::combine_parts(const std::vector<std::shared_ptr<const ParamResult>>& maps,
                                                          const std::vector<ChartToPack>& boxes,
                                                          const std::vector<Eigen::Vector2d>& offset,
                                                          const std::vector<double>& scale) const {
  const TriMesh& m = prepared.mesh;
  const int n_parts = static_cast<int>(parts.size());
  double total_3d = 0;
  for (const ChartToPack& b : boxes) total_3d += b.area_3d;
  auto out = std::make_shared<ParamResult>();
  int added_vertices = 0, added_faces = 0;
  Eigen::Index uv_rows = 0;
  for (const auto& r : maps) {
    added_vertices += r->inserted_vertices;
    uv_rows += r->uv.uv.rows();
  }
  for (int p = 0; p < n_parts; ++p) added_faces += maps[p]->mesh.n_faces() - static_cast<int>(parts[p].faces.size());
  const int nv0 = m.n_vertices(), nf0 = m.n_faces();
  out->mesh.V.resize(nv0 + added_vertices, 3);
  out->mesh.V.topRows(nv0) = m.V;
  out->mesh.F.resize(nf0 + added_faces, 3);
  out->uv.uv.resize(uv_rows, 2);
  out->uv.F_uv.resize(nf0 + added_faces, 3);
  out->face_parent.assign(static_cast<size_t>(nf0 + added_faces), -1);
  int next_vertex = nv0, next_face = nf0;
  Eigen::Index next_uv = 0;
  double uv_total = 0;
  for (int p = 0; p < n_parts; ++p) uv_total += scale[p] * scale[p] * boxes[p].area_uv;
  for (int p = 0; p < n_parts; ++p) {
    const ParamResult& r = *maps[p];
    const Part& part = parts[p];
    const int nv_p = static_cast<int>(part.vertices.size()), nf_p = static_cast<int>(part.faces.size());
    std::vector<int> global(static_cast<size_t>(r.mesh.n_vertices()));
    for (int j = 0; j < r.mesh.n_vertices(); ++j) {
      if (j < nv_p) {
        global[j] = part.vertices[j];
      } else {
        global[j] = next_vertex;
        out->mesh.V.row(next_vertex++) = r.mesh.V.row(j);
      }
    }
    for (int i = 0; i < r.mesh.n_faces(); ++i) {
      const int g = i < nf_p ? part.faces[i] : next_face++;
      for (int k = 0; k < 3; ++k) out->mesh.F(g, k) = global[r.mesh.F(i, k)];
      out->uv.F_uv.row(g) = r.uv.F_uv.row(i).array() + static_cast<int>(next_uv);
      out->face_parent[g] = part.faces[r.face_parent[i]];
    }
    for (Eigen::Index i = 0; i < r.uv.uv.rows(); ++i)
      out->uv.uv.row(next_uv + i) = (offset[p] + scale[p] * (r.uv.uv.row(i).transpose() - boxes[p].lo)).transpose();
    next_uv += r.uv.uv.rows();

    ChartReport c;
    c.faces = nf_p;
    c.vertices = nv_p;
    c.first_face = part.faces[0];
    const RepairResult& pr = part.project->prepared();
    c.genus = pr.report.genus;
    c.boundary_loops = pr.report.boundary_loops.value_or(0);
    c.was_cut = r.was_cut;
    c.domain = r.options.domain;
    c.cut_percent = r.was_cut ? r.cut.cut_percent : 0;
    c.inserted_vertices = r.inserted_vertices;
    c.metrics = r.metrics;
    c.scale = scale[p];
    c.lo = offset[p];
    c.hi = offset[p] + scale[p] * (boxes[p].hi - boxes[p].lo);
    c.area_share = boxes[p].area_3d / total_3d;
    c.uv_share = scale[p] * scale[p] * boxes[p].area_uv / uv_total;
    out->charts.push_back(c);
    out->was_cut = out->was_cut || r.was_cut;
    out->inserted_vertices += r.inserted_vertices;
    out->chords_on_a_side += r.chords_on_a_side;
    out->iterations = std::max(out->iterations, r.iterations);
    out->polish_steps = std::max(out->polish_steps, r.polish_steps);
    for (const auto& [stage, t] : r.time_ms) out->time_ms[stage] += t;
  }
  out->metrics = uv_metrics(out->mesh, out->uv);
  return out;
}

Project Project::unmapped_copy() const {
  Project p;
  p.impl_->input = impl_->input;
  p.impl_->prepared = impl_->prepared;
  p.impl_->prepared_of_input = impl_->prepared_of_input;
  p.impl_->genus = impl_->genus;
  p.impl_->local_vertex = impl_->local_vertex;
  for (const Impl::Part& part : impl_->parts)
    p.impl_->parts.push_back({part.faces, part.vertices, std::make_unique<Project>(part.project->unmapped_copy())});
  return p;
}

Project::Project() : impl_(std::make_unique<Impl>()) {}

Project::~Project() = default;
Project::Project(Project&&) noexcept = default;
Project& Project::operator=(Project&&) noexcept = default;

const TriMesh& Project::input() const { return impl_->input; }
const RepairResult& Project::prepared() const { return impl_->prepared; }
int Project::parts() const { return impl_->parts.empty() ? 1 : static_cast<int>(impl_->parts.size()); }

void Project::check_regions(const RegionSets& sets) const {
  const int n = impl_->input.n_faces();
  std::vector<int> group_of;
  for (size_t g = 0; g < sets.groups.size(); ++g)
    for (int f : sets.groups[g].faces) {
      if (f < 0 || f >= n)
        throw InvalidInput("selection: group '" + sets.groups[g].name + "' face id " + std::to_string(f) + " out of range [0, " +
                           std::to_string(n) + ")");
      if (group_of.empty()) group_of.assign(static_cast<size_t>(n), -1);
      int& of = group_of[static_cast<size_t>(f)];
      if (of >= 0 && of != static_cast<int>(g))
        throw InvalidInput("selection: face " + std::to_string(f) + " is in groups '" + sets.groups[static_cast<size_t>(of)].name +
                           "' and '" + sets.groups[g].name + "'");
      of = static_cast<int>(g);
    }
  for (const auto* list : {&sets.adjust, &sets.fixed})
    for (int f : *list)
      if (f < 0 || f >= n)
        throw InvalidInput("selection: " + std::string(list == &sets.adjust ? "adjust" : "fixed") + " face id " +
                           std::to_string(f) + " out of range [0, " + std::to_string(n) + ")");
}

std::vector<int> Project::input_faces_of(const std::vector<int>& prepared_faces) const {
  std::vector<int> out;
  out.reserve(prepared_faces.size());
  for (int f : prepared_faces) {
    require(f >= 0 && f < mesh().n_faces(), "project", "face id " + std::to_string(f) + " out of range");
    out.push_back(impl_->prepared.kept_faces[f]);
  }
  return out;
}

ParamOptions Project::seam_options(ParamOptions o, const RegionSets& sets) const {
  const TriMesh& m = mesh();
  for (const auto& [a, b] : sets.seams)
    if (a < 0 || b < 0 || a >= m.n_vertices() || b >= m.n_vertices())
      throw InvalidInput("seams: vertex pair (" + std::to_string(a) + ", " + std::to_string(b) + ") out of range [0, " +
                         std::to_string(m.n_vertices()) + ")");
  o.cut.seams.insert(o.cut.seams.end(), sets.seams.begin(), sets.seams.end());
  for (int f : sets.no_seam)
    if (f < 0 || f >= impl_->input.n_faces())
      throw InvalidInput("selection: no_seam face id " + std::to_string(f) + " out of range [0, " +
                         std::to_string(impl_->input.n_faces()) + ")");
  std::vector<int> faces = prepared_faces_of(sets.no_seam);
  if (sets.seams_avoid_adjust) {
    const std::vector<int> a = prepared_faces_of(all_adjust(sets));
    faces.insert(faces.end(), a.begin(), a.end());
  }
  // the edges of those faces (measured: also keeping the cut off every edge that merely touches
  // their vertices leaves fandisk's creases 6 cut edges instead of 11, but L2 1.457 instead of 1.205)
  for (int f : faces)
    for (int k = 0; k < 3; ++k) o.cut.avoid_edges.push_back({m.F(f, k), m.F(f, (k + 1) % 3)});
  return o;
}

std::vector<int> Project::sharp_faces(double angle_deg) const {
  return input_faces_of(faces_at_sharp_edges(mesh(), Connectivity(mesh().F, mesh().n_vertices()), angle_deg));
}

std::vector<int> Project::sphere_faces(const Eigen::Vector3d& center, double radius) const {
  return input_faces_of(faces_in_sphere(mesh(), center, radius));
}

std::vector<int> Project::grown_faces(const std::vector<int>& input_faces, int rings) const {
  return input_faces_of(grow_faces(mesh(), prepared_faces_of(input_faces), rings));
}

std::vector<int> Project::prepared_faces_of(const std::vector<int>& input_faces) const {
  check_regions({input_faces, {}});
  std::vector<int> out;
  out.reserve(input_faces.size());
  for (int f : input_faces)
    if (impl_->prepared_of_input[f] >= 0) out.push_back(impl_->prepared_of_input[f]);
  return out;
}

RegionSets Project::prepared_regions(const RegionSets& sets, int* n_both) const {
  check_regions(sets);
  const std::vector<int> adjust = all_adjust(sets);  // a group's faces are R_a faces
  const std::vector<Region> labels = region_labels({prepared_faces_of(adjust), prepared_faces_of(sets.fixed)},
                                                   mesh().n_faces(), n_both);
  RegionSets out;
  for (int f = 0; f < mesh().n_faces(); ++f) {
    if (labels[f] == Region::Adjust) out.adjust.push_back(f);
    if (labels[f] == Region::Fixed) out.fixed.push_back(f);
  }
  return out;
}

std::vector<Region> Project::map_labels(const RegionSets& sets) const { return map_labels(sets, *impl_->require_initial()); }

std::vector<Region> Project::map_labels(const RegionSets& sets, const ParamResult& init) const {
  const std::vector<Region> base = region_labels(prepared_regions(sets), mesh().n_faces());
  std::vector<Region> labels(init.mesh.n_faces());
  for (int f = 0; f < init.mesh.n_faces(); ++f) labels[f] = base[init.face_parent[f]];
  return labels;
}

std::vector<int> Project::input_faces_of_map(const ParamResult* init) const {
  const int nf = init ? init->mesh.n_faces() : mesh().n_faces();
  std::vector<int> out(nf);
  for (int f = 0; f < nf; ++f) out[f] = impl_->prepared.kept_faces[init ? init->face_parent[f] : f];
  return out;
}

std::shared_ptr<const ParamResult> Project::Impl::adopt_parts(const TriMesh& map_mesh, const UvMap& uv) {
  const TriMesh& m = prepared.mesh;
  const int nv = m.n_vertices(), nf = m.n_faces(), n_parts = static_cast<int>(parts.size());
  auto refuse = [&](const std::string& why) {
    throw InvalidInput("init map: its mesh is not this mesh or a refinement of it by vertex insertion (" + why + ")");
  };
  if (map_mesh.n_vertices() < nv || map_mesh.n_faces() < nf) refuse("it has fewer vertices or faces than this mesh");
  if (!(map_mesh.V.topRows(nv) == m.V)) refuse("the first " + std::to_string(nv) + " vertices differ");
  if (uv.F_uv.rows() != map_mesh.n_faces()) refuse("its UV faces are not its faces");
  // the part of every map face: of its repaired face, or (appended faces) of a vertex it shares
  std::vector<int> part_of_vertex(static_cast<size_t>(map_mesh.n_vertices()), -1);
  for (int p = 0; p < n_parts; ++p)
    for (int v : parts[p].vertices) part_of_vertex[v] = p;
  std::vector<int> part_of_face(static_cast<size_t>(map_mesh.n_faces()), -1);
  for (int p = 0; p < n_parts; ++p)
    for (int f : parts[p].faces) part_of_face[f] = p;
  for (int pass = 0; pass < 8; ++pass) {  // appended faces reach their part through shared vertices
    bool open = false;
    for (int f = 0; f < map_mesh.n_faces(); ++f) {
      if (part_of_face[f] < 0)
        for (int k = 0; k < 3 && part_of_face[f] < 0; ++k) part_of_face[f] = part_of_vertex[map_mesh.F(f, k)];
      if (part_of_face[f] < 0) {
        open = true;
        continue;
      }
      for (int k = 0; k < 3; ++k) {
        int& pv = part_of_vertex[map_mesh.F(f, k)];
        if (pv < 0) pv = part_of_face[f];
        else if (pv != part_of_face[f]) refuse("face " + std::to_string(f) + " joins two parts");
      }
    }
    if (!open) break;
  }
  for (int f = 0; f < map_mesh.n_faces(); ++f)
    if (part_of_face[f] < 0) refuse("face " + std::to_string(f) + " touches no part of this mesh");
  std::vector<std::shared_ptr<const ParamResult>> maps(static_cast<size_t>(n_parts));
  std::vector<ChartToPack> boxes(static_cast<size_t>(n_parts));
  std::vector<Eigen::Vector2d> offset(static_cast<size_t>(n_parts));
  std::vector<double> scale(static_cast<size_t>(n_parts));
  for (int p = 0; p < n_parts; ++p) {
    const Part& part = parts[p];
    std::vector<int> local(static_cast<size_t>(map_mesh.n_vertices()), -1);
    for (size_t i = 0; i < part.vertices.size(); ++i) local[part.vertices[i]] = static_cast<int>(i);
    int next = static_cast<int>(part.vertices.size());
    std::vector<int> vertices = part.vertices;
    for (int v = nv; v < map_mesh.n_vertices(); ++v)
      if (part_of_vertex[v] == p) local[v] = next++, vertices.push_back(v);
    std::vector<int> faces = part.faces;
    for (int f = nf; f < map_mesh.n_faces(); ++f)
      if (part_of_face[f] == p) faces.push_back(f);
    TriMesh sub;
    sub.V.resize(static_cast<Eigen::Index>(vertices.size()), 3);
    for (size_t i = 0; i < vertices.size(); ++i) sub.V.row(static_cast<Eigen::Index>(i)) = map_mesh.V.row(vertices[i]);
    sub.F.resize(static_cast<Eigen::Index>(faces.size()), 3);
    UvMap sub_uv;
    sub_uv.F_uv.resize(static_cast<Eigen::Index>(faces.size()), 3);
    std::vector<int> uv_local(static_cast<size_t>(uv.uv.rows()), -1);
    std::vector<int> uv_rows;
    for (size_t i = 0; i < faces.size(); ++i)
      for (int k = 0; k < 3; ++k) {
        const int v = local[map_mesh.F(faces[i], k)];
        if (v < 0) refuse("face " + std::to_string(faces[i]) + " leaves its part");
        sub.F(static_cast<Eigen::Index>(i), k) = v;
        const int t = uv.F_uv(faces[i], k);
        if (t < 0 || t >= uv.uv.rows()) refuse("a UV index is out of range");
        if (uv_local[t] < 0) uv_local[t] = static_cast<int>(uv_rows.size()), uv_rows.push_back(t);
        sub_uv.F_uv(static_cast<Eigen::Index>(i), k) = uv_local[t];
      }
    // the chart back onto the unit square: its UV box, stretched to [0, 1]^2
    sub_uv.uv.resize(static_cast<Eigen::Index>(uv_rows.size()), 2);
    for (size_t i = 0; i < uv_rows.size(); ++i) sub_uv.uv.row(static_cast<Eigen::Index>(i)) = uv.uv.row(uv_rows[i]);
    const Eigen::Vector2d lo = sub_uv.uv.colwise().minCoeff().transpose(), hi = sub_uv.uv.colwise().maxCoeff().transpose();
    const Eigen::Vector2d size = hi - lo;
    if (!(size.minCoeff() > 0)) throw InvalidInput("init map: " + part_name(p) + "'s chart has no area");
    const double side = size.maxCoeff();
    for (Eigen::Index i = 0; i < sub_uv.uv.rows(); ++i) {
      Eigen::Vector2d t = (sub_uv.uv.row(i).transpose() - lo) / side;
      for (int c = 0; c < 2; ++c) t(c) = std::clamp(t(c), 0.0, 1.0);
      sub_uv.uv.row(i) = t.transpose();
    }
    std::string square_failure = "its UV box is not square";
    if (std::abs(size.x() - size.y()) <= 1e-5 * side) {  // a square chart (float32 UVs of glTF allowed for)
      try {
        maps[p] = part.project->adopt_map(sub, sub_uv);
      } catch (const InvalidOption&) {
        throw;
      } catch (const InvalidInput& e) {
        square_failure = e.what();
      }
    }
    if (!maps[p]) {  // a part on the circle: its chart as it is (no geometry image; a remesh keeps it)
      if (faces.size() != part.faces.size()) refuse(part_name(p) + "'s chart is no square map (" + square_failure + ")");
      auto circle = std::make_shared<ParamResult>();
      circle->mesh = sub;
      circle->uv = sub_uv;
      circle->metrics = uv_metrics(sub, sub_uv);
      circle->face_parent.resize(faces.size());
      std::iota(circle->face_parent.begin(), circle->face_parent.end(), 0);
      circle->options.domain = Domain::Circle;
      if (circle->metrics.flipped > 0) refuse(part_name(p) + "'s chart has flipped triangles");
      maps[p] = circle;
    }
    boxes[p].lo = Eigen::Vector2d::Zero();
    boxes[p].hi = Eigen::Vector2d::Ones();
    const FaceStretch fs = face_stretch(maps[p]->mesh, maps[p]->uv);
    boxes[p].area_3d = fs.area_3d.sum();
    boxes[p].area_uv = fs.area_uv.cwiseAbs().sum();
    offset[p] = lo;
    scale[p] = side;
    boxes[p].hi = size / side;
  }
  auto out = combine_parts(maps, boxes, offset, scale);
  part_maps = maps;
  double covered = 0;
  for (int p = 0; p < n_parts; ++p) covered += scale[p] * scale[p] * boxes[p].area_uv;
  out->packing_efficiency = covered;
  return out;
}

std::shared_ptr<const RemeshReport> Project::Impl::remesh_parts(Project& self, MapSlot slot, const RemeshOptions& o,
                                                                const RegionSets& sets) {
  const auto t0 = std::chrono::steady_clock::now();
  if (slot != MapSlot::Initial)
    throw InvalidInput(std::string("project: no ") + to_string(slot) + " map of a mesh with several parts (assist needs one part)");
  const auto init = require_initial();
  check_options(o);
  const int n_parts = static_cast<int>(parts.size());
  auto r = std::make_shared<RemeshReport>();
  r->slot = slot;
  r->n = o.grid;
  r->options = o;
  r->options.on_progress = {};
  RemeshResult& all = r->remesh;
  std::vector<Eigen::RowVector3d> sv, rv;
  std::vector<Eigen::RowVector3i> sf, rf, suvf;
  std::vector<Eigen::RowVector2d> suv;
  int kept_as_is = 0;
  std::string first_kept;
  for (int p = 0; p < n_parts; ++p) {
    if (init->charts.at(p).domain != Domain::Square) {
      // A part on the circle has no geometry image: it goes into the remesh as it is (its
      // triangles and its atlas UVs), so the remesh keeps every part, closed where it was.
      const ParamResult& q = *part_maps.at(static_cast<size_t>(p));
      const ChartReport& c = init->charts[p];
      const int sbase = static_cast<int>(sv.size()), ubase = static_cast<int>(suv.size());
      for (int v = 0; v < q.mesh.n_vertices(); ++v) sv.push_back(q.mesh.V.row(v));
      for (int f = 0; f < q.mesh.n_faces(); ++f) sf.push_back(q.mesh.F.row(f).array() + sbase);
      const Eigen::Vector2d qlo = q.uv.uv.colwise().minCoeff().transpose();
      for (Eigen::Index t = 0; t < q.uv.uv.rows(); ++t) suv.push_back((c.lo + c.scale * (q.uv.uv.row(t).transpose() - qlo)).transpose());
      for (Eigen::Index f = 0; f < q.uv.F_uv.rows(); ++f) suvf.push_back(q.uv.F_uv.row(f).array() + ubase);
      if (kept_as_is++ == 0) first_kept = part_name(p);
      continue;
    }
    RemeshOptions po = o;
    po.evaluate = false;  // measured once, on the whole remesh
    po.on_progress = {};
    if (o.on_progress) o.on_progress("remesh part " + std::to_string(p + 1) + "/" + std::to_string(n_parts), double(p) / n_parts * 0.6);
    std::shared_ptr<const RemeshReport> rp;
    try {
      rp = parts[p].project->remesh(MapSlot::Initial, po);
    } catch (const InvalidOption&) {
      throw;
    } catch (const InvalidInput& e) {
      throw InvalidInput(part_name(p) + ": " + e.what(), e.hint);
    }
    const RemeshResult& q = rp->remesh;
    const ChartReport& c = init->charts[p];
    const int sbase = static_cast<int>(sv.size()), rbase = static_cast<int>(rv.size()), ubase = static_cast<int>(suv.size());
    for (int v = 0; v < q.stitched.n_vertices(); ++v) sv.push_back(q.stitched.V.row(v));
    for (int f = 0; f < q.stitched.n_faces(); ++f) sf.push_back(q.stitched.F.row(f).array() + sbase);
    for (Eigen::Index t = 0; t < q.stitched_uv.uv.rows(); ++t)
      suv.push_back((c.lo + c.scale * q.stitched_uv.uv.row(t).transpose()).transpose());
    for (Eigen::Index f = 0; f < q.stitched_uv.F_uv.rows(); ++f) suvf.push_back(q.stitched_uv.F_uv.row(f).array() + ubase);
    for (int v = 0; v < q.raw.n_vertices(); ++v) rv.push_back(q.raw.V.row(v));
    for (int f = 0; f < q.raw.n_faces(); ++f) rf.push_back(q.raw.F.row(f).array() + rbase);
    if (p == 0) all.image = q.image;
    all.dropped_faces += q.dropped_faces;
    all.tips += q.tips;
    if (rp->fit == GridFit::Requantize) r->fit = GridFit::Requantize;
    r->max_uv_displacement = std::max(r->max_uv_displacement, rp->max_uv_displacement);
    r->moved_nodes += rp->moved_nodes;
    if (r->requantized_by.empty()) r->requantized_by = rp->requantized_by;
    r->topology_kept = r->topology_kept && rp->topology_kept;
    for (const std::string& w : rp->warnings) r->warnings.push_back(part_name(p) + ": " + w);
    for (const auto& [stage, ms] : rp->time_ms) r->time_ms[stage] += ms;
    r->parts.push_back(rp);
  }
  if (kept_as_is > 0)
    r->warnings.push_back(std::to_string(kept_as_is) + " part(s) mapped on the circle have no geometry image and are kept as they are in the remesh; first " +
                          first_kept);
  if (kept_as_is == n_parts) throw InvalidInput("project: no part of the mesh is mapped on the square: there is no geometry image to make");
  auto fill = [](TriMesh& t, const std::vector<Eigen::RowVector3d>& V, const std::vector<Eigen::RowVector3i>& F) {
    t.V.resize(static_cast<Eigen::Index>(V.size()), 3);
    for (size_t i = 0; i < V.size(); ++i) t.V.row(static_cast<Eigen::Index>(i)) = V[i];
    t.F.resize(static_cast<Eigen::Index>(F.size()), 3);
    for (size_t i = 0; i < F.size(); ++i) t.F.row(static_cast<Eigen::Index>(i)) = F[i];
  };
  fill(all.stitched, sv, sf);
  fill(all.raw, rv, rf);
  all.stitched_uv.uv.resize(static_cast<Eigen::Index>(suv.size()), 2);
  for (size_t i = 0; i < suv.size(); ++i) all.stitched_uv.uv.row(static_cast<Eigen::Index>(i)) = suv[i];
  all.stitched_uv.F_uv.resize(static_cast<Eigen::Index>(suvf.size()), 3);
  for (size_t i = 0; i < suvf.size(); ++i) all.stitched_uv.F_uv.row(static_cast<Eigen::Index>(i)) = suvf[i];
  r->check = validate(all.stitched);
  r->input_genus = genus;
  if (o.evaluate) {
    const auto t1 = std::chrono::steady_clock::now();
    HausdorffOptions ho = o.hausdorff;
    ho.on_progress = [&](double f) { if (o.on_progress) o.on_progress("Hausdorff distance", 0.6 + 0.3 * f); };
    r->hausdorff = hausdorff(prepared.mesh, all.stitched, ho);
    const RegionSets painted = self.prepared_regions(sets);
    r->adjust_faces = static_cast<int>(painted.adjust.size());
    if (!painted.adjust.empty()) {
      HausdorffOptions ha = o.hausdorff;
      ha.faces_a = painted.adjust;
      r->hausdorff_adjust = hausdorff(prepared.mesh, all.stitched, ha);
    }
    r->time_ms["hausdorff"] = ms_since(t1);
  }
  r->time_ms["total"] = ms_since(t0);
  if (o.on_progress) o.on_progress("done", 1.0);
  std::lock_guard lock(mutex);
  if (initial == init) remeshes[slot] = r;
  return r;
}

std::shared_ptr<const ParamResult> Project::map(const ParamOptions& o) {
  if (!impl_->parts.empty()) {
    check_options(o);
    const auto t0 = std::chrono::steady_clock::now();
    std::vector<std::string> warnings;
    auto r = impl_->map_parts(o, &warnings);
    auto pr = std::const_pointer_cast<ParamResult>(r);
    pr->time_ms["total"] = ms_since(t0);
    if (impl_->prepare_ms > 0) pr->time_ms["prepare"] = std::exchange(impl_->prepare_ms, 0.0);
    impl_->requested_cut.reset();
    impl_->publish_initial(r, std::move(warnings));
    return r;
  }
  const TriMesh& m = mesh();
  const Connectivity conn(m.F, m.n_vertices());
  // A nearly closed disk (a scan with one small hole) maps badly as it is: its whole surface is
  // pressed into the disk its short boundary spans (armadillo with a 36-face hole: L2 3.60, with
  // the augmentation 1.62). Below kNearlyClosed (boundary length / sqrt(area); a flat round disk
  // has 3.54, camelhead's neck 1.00, armadillo's holes of 36-401 faces 0.10-0.34) the automatic
  // setting maps it both ways and keeps the lower L2.
  constexpr double kNearlyClosed = 0.5;
  if (o.cut.augment < 0 && o.cut.seams.empty() && conn.is_disk()) {
    double boundary = 0, area = 0;
    for (int h = 0; h < conn.n_halfedges(); ++h)
      if (conn.is_boundary_halfedge(h)) boundary += (m.V.row(conn.to(h)) - m.V.row(conn.from(h))).norm();
    for (int f = 0; f < m.n_faces(); ++f)
      area += 0.5 * (m.V.row(m.F(f, 1)) - m.V.row(m.F(f, 0))).cross(m.V.row(m.F(f, 2)) - m.V.row(m.F(f, 0))).norm();
    const double ratio = boundary / std::sqrt(area);
    if (ratio < kNearlyClosed) {
      ParamOptions plain = o, augmented = o;
      plain.cut.augment = 0;
      augmented.cut.augment = 1;
      std::shared_ptr<const ParamResult> as_disk, cut;
      std::string disk_failure;
      try {
        as_disk = map(plain);
      } catch (const InvalidOption&) {
        throw;
      } catch (const InvalidInput& e) {  // e.g. a 3-vertex hole: no square boundary
        disk_failure = e.what();
      } catch (const SolverFailure& e) {
        disk_failure = e.what();
      }
      std::vector<std::string> disk_warnings = as_disk ? warnings() : std::vector<std::string>{};
      try {
        cut = map(augmented);
      } catch (const InvalidOption&) {
        throw;
      } catch (const InvalidInput&) {
        if (!as_disk) throw;
      } catch (const SolverFailure&) {
        if (!as_disk) throw;
      }
      std::ostringstream w;
      w << "the disk's boundary is short (length " << ratio << " x sqrt(area), below " << kNearlyClosed << "): mapped as it is (";
      if (as_disk) w << "L2 " << as_disk->metrics.l2_stretch;
      else w << "failed: " << disk_failure;
      w << ") and with cut augmentation (" << (cut ? "L2 " + std::to_string(cut->metrics.l2_stretch) : std::string("failed")) << "), ";
      const bool keep_cut = cut && (!as_disk || cut->metrics.l2_stretch < as_disk->metrics.l2_stretch);
      w << (keep_cut ? "kept the augmented map" : "kept the disk's") << " (augmentation on or off chooses)";
      std::vector<std::string> kept_warnings = keep_cut ? warnings() : disk_warnings;
      kept_warnings.push_back(w.str());
      auto copy = std::make_shared<ParamResult>(*(keep_cut ? cut : as_disk));  // the published one stays as it was
      copy->options.cut.augment = -1;  // what was asked
      std::shared_ptr<const ParamResult> kept = copy;
      impl_->preview_spring.reset();
      impl_->preview_conn.reset();
      impl_->preview_map_conn.reset();
      impl_->publish_initial(kept, std::move(kept_warnings));
      return kept;
    }
  }
  const CutOptions co = detail::effective_cut_options(o);
  const bool needs_cut = detail::needs_cut(conn, o);
  if (!needs_cut) detail::avoid_flags(conn, o.cut.avoid_edges);  // a disk is not cut, but its pairs must still be edges
  auto compute = [&](const ParamOptions& po) {
    const CutOptions pco = detail::effective_cut_options(po);
    const auto t0 = std::chrono::steady_clock::now();
    if (needs_cut && !(impl_->cut && same_cut_options(pco, impl_->cut_options))) {
      impl_->cut_solver.reset();
      impl_->cut = std::make_shared<const CutResult>(detail::cut_to_disk(m, conn, pco, &impl_->cut_solver));
      impl_->cut_options = pco;
      if (po.on_progress) po.on_progress("cut", 1.0);
    }
    const double cut_ms = ms_since(t0);
    auto pr = std::make_shared<ParamResult>(
        detail::parameterize(m, po, needs_cut ? impl_->cut.get() : nullptr, impl_->cut_solver.get(), true));
    pr->options = without_callbacks(po);
    impl_->cut_solver.reset();  // its factorisation served this map's first solve
    // The cache keeps cut_to_disk()'s result with its alternatives: which candidate serves a map
    // depends on the map's options (grid, domain), so the next map chooses again.
    if (needs_cut) pr->time_ms["cut"] = cut_ms;
    return pr;
  };
  std::vector<std::string> warnings;
  // Loops (genus >= 1) that cross as few avoided edges as they can may wind so badly that the
  // square map suffers (3holes, one handle painted: L2 1.72 -> 2.44). Above kAvoidL2Margin times
  // the unavoided map's L2, the loops pay kSoftAvoid times an avoided edge's length instead; if
  // that is still above, the avoidance is dropped. Each is said; the decision is kept for an
  // equal request, and the cut cache keeps the cut that was published.
  constexpr double kAvoidL2Margin = 1.1, kSoftAvoid = 4;
  const bool may_fall_back =
      needs_cut && !o.cut.avoid_edges.empty() && o.cut.avoid_soft == 0 && conn.n_boundary_loops() == 0 && conn.genus() > 0;
  std::shared_ptr<ParamResult> r;
  if (may_fall_back && impl_->avoid_choice && same_cut_options(co, impl_->avoid_choice->requested)) {
    ParamOptions run = o;
    if (impl_->avoid_choice->plain) run.cut.avoid_edges.clear();
    else run.cut.avoid_soft = impl_->avoid_choice->soft;
    r = compute(run);
    if (!impl_->avoid_choice->warning.empty()) warnings.push_back(impl_->avoid_choice->warning);
  } else {
    r = compute(o);
    if (may_fall_back) {
      Impl::AvoidChoice choice{co, false, 0, {}};
      auto keep_cut = std::make_pair(impl_->cut, impl_->cut_options);  // the hard cut's
      try {
        ParamOptions plain_o = o;
        plain_o.cut.avoid_edges.clear();
        const auto plain = compute(plain_o);
        const double limit = kAvoidL2Margin * plain->metrics.l2_stretch, hard = r->metrics.l2_stretch;
        if (!(hard <= limit)) {
          auto plain_cut = std::make_pair(impl_->cut, impl_->cut_options);
          ParamOptions soft_o = o;
          soft_o.cut.avoid_soft = kSoftAvoid;
          auto soft = compute(soft_o);
          std::ostringstream w;
          w << "keeping the cut's loops off the avoided faces as far as the topology allows would raise L2 from "
            << plain->metrics.l2_stretch << " to " << hard;
          if (soft->metrics.l2_stretch <= limit) {
            w << "; they cross them at " << kSoftAvoid << "x the edge length instead (L2 " << soft->metrics.l2_stretch << ")";
            r = std::move(soft);
            choice.soft = kSoftAvoid;
            keep_cut = {impl_->cut, impl_->cut_options};
          } else {
            w << " (" << soft->metrics.l2_stretch << " when they cost " << kSoftAvoid << "x): the cut does not avoid them";
            r = std::const_pointer_cast<ParamResult>(plain);
            choice.plain = true;
            keep_cut = plain_cut;
          }
          choice.warning = w.str();
          warnings.push_back(choice.warning);
        }
        impl_->avoid_choice = choice;
      } catch (const SolverFailure&) {  // the avoiding map stands; cancellation passes
      } catch (const InvalidInput&) {
      }
      impl_->cut_solver.reset();
      std::tie(impl_->cut, impl_->cut_options) = keep_cut;
    }
  }
  impl_->requested_cut = co;
  if (impl_->prepare_ms > 0) r->time_ms["prepare"] = std::exchange(impl_->prepare_ms, 0.0);  // once per project
  impl_->preview_spring.reset();
  impl_->preview_conn.reset();
  impl_->preview_map_conn.reset();
  impl_->weights_recovered = true;
  if (!r->cut.seams_refused.empty()) {
    std::string list;
    for (int i : r->cut.seams_refused) list += (list.empty() ? "" : ", ") + std::to_string(i);
    warnings.push_back(std::to_string(r->cut.seams_refused.size()) + " requested seam(s) left out (index " + list +
                       "): each would close a loop of the cut and cut a piece off the disk");
  }
  if (r->cut.avoided_cut > 0)  // the topology needed them: a handle inside the region, a region around a hole
    warnings.push_back("the cut still crosses " + std::to_string(r->cut.avoided_cut) +
                       " edge(s) of the faces it should keep off (no_seam, or R_a with seams_avoid_adjust): " +
                       (r->options.cut.avoid_soft > 0 ? std::string("the loops pay more for them but may take them")
                                                      : std::string("the cut needs them: a handle inside the region, or a point the cut must reach that the region surrounds")));
  impl_->publish_initial(r, std::move(warnings));
  return r;
}

std::shared_ptr<const ParamResult> Project::adopt_map(const TriMesh& map_mesh, const UvMap& uv) {
  if (!impl_->parts.empty()) {
    auto r = impl_->adopt_parts(map_mesh, uv);
    impl_->requested_cut.reset();
    impl_->publish_initial(r, {});
    return r;
  }
  const TriMesh& m = mesh();
  std::string why;
  std::optional<AdoptedMesh> am = adopt_mesh(m, map_mesh, uv, &why);
  if (!am) throw InvalidInput("init map: its mesh is not this mesh or a refinement of it by vertex insertion (" + why + ")");
  auto r = std::make_shared<ParamResult>(detail::chart_of_uv(am->mesh, am->uv));
  r->face_parent = am->parent;
  r->inserted_vertices = am->mesh.n_vertices() - m.n_vertices();
  impl_->preview_spring.reset();
  impl_->preview_conn.reset();
  impl_->preview_map_conn.reset();
  impl_->weights_recovered = false;
  impl_->requested_cut.reset();
  impl_->publish_initial(r, {});
  return r;
}

std::shared_ptr<const ParamResult> Project::initial() const {
  std::lock_guard lock(impl_->mutex);
  return impl_->initial;
}

std::shared_ptr<const AssistResult> Project::assist(const RegionSets& sets, const AssistOptions& o) {
  impl_->require_one_part("assist");
  const std::vector<Region> labels = map_labels(sets);
  const auto init = o.solver == AssistSolver::Spring ? impl_->initial_with_weights() : impl_->require_initial();
  AssistOptions run = o;
  if (run.adjust_ratio == 0 && sets.adjust_ratio > 0) {  // the selection's target, named as such
    in_range(sets.adjust_ratio, 1.01, 100, "selection adjust_ratio", " (or 0: no target)");
    run.adjust_ratio = sets.adjust_ratio;
  }
  check_options(run);
  std::vector<RatioGroup> groups;
  if (sets.groups.size() > kMaxGroups)
    throw InvalidInput("selection: " + std::to_string(sets.groups.size()) + " groups, at most " + std::to_string(kMaxGroups));
  if (!sets.groups.empty()) {
    // Each group's faces on the map's mesh: the faces whose parent is one of its prepared faces.
    std::vector<int> group_of(static_cast<size_t>(mesh().n_faces()), -1);
    for (size_t g = 0; g < sets.groups.size(); ++g) {
      const AdjustGroup& ag = sets.groups[g];
      if (ag.adjust_ratio != 0) in_range(ag.adjust_ratio, 1.01, 100, "group '" + ag.name + "' adjust_ratio", " (or 0: no target)");
      for (int f : prepared_faces_of(ag.faces)) group_of[static_cast<size_t>(f)] = static_cast<int>(g);
      groups.push_back({ag.name, {}, ag.adjust_ratio});
    }
    for (int f = 0; f < init->mesh.n_faces(); ++f)
      if (const int g = group_of[static_cast<size_t>(init->face_parent[f])]; g >= 0) groups[static_cast<size_t>(g)].faces.push_back(f);
  }
  auto ar = uvbrush::assist(*init, labels, mesh().n_vertices(), run, groups);
  ar.regions = sets;
  if (!sets.seams.empty() || !sets.no_seam.empty() || sets.seams_avoid_adjust) {
    // The seam controls shape the initial map's cut (seam_options()); an initial map made without
    // them (adopted from a file, or mapped before they were drawn) keeps its own cut.
    // Compared with what the last map() was asked (its fallback may have run otherwise, and says so).
    ParamOptions base = init->options;
    base.cut.seams.clear(), base.cut.avoid_edges.clear();
    const ParamOptions want = seam_options(base, sets);
    const std::optional<CutOptions> asked = impl_->requested_cut;
    if (!asked || want.cut.seams != asked->seams || want.cut.avoid_edges != asked->avoid_edges)
      ar.warnings.insert(ar.warnings.begin(),
                         "the seam controls (seams, no_seam, seams_avoid_adjust) shape the initial map's cut, and this "
                         "initial map was made without them (an adopted init map, or one mapped before): they do not apply");
  }
  if (const int both = count_both(sets); both > 0)
    ar.warnings.insert(ar.warnings.begin(), std::to_string(both) + " face(s) are in both regions; they are fixed");
  // Density is a share of UV area over a share of 3D area, and R_f's UV area is frozen: with no free
  // face left, R_a's share (hence its density) cannot change whatever the solver does.
  if (ar.adjust.faces == 0 && ar.fixed.faces >= init->mesh.n_faces())
    ar.warnings.insert(ar.warnings.begin(), "every face is in R_f: the map cannot change");
  else if (ar.adjust.faces > 0 && ar.adjust.faces + ar.fixed.faces >= init->mesh.n_faces())
    ar.warnings.insert(ar.warnings.begin(), "every face is in R_a or R_f: no free face is left to give up texels, so R_a's density cannot rise");
  auto r = std::make_shared<const AssistResult>(std::move(ar));
  std::lock_guard lock(impl_->mutex);
  impl_->assisted[slot_of(o.solver)] = r;
  impl_->remeshes.erase(slot_of(o.solver));
  return r;
}

void Project::prepare_preview() {
  impl_->require_one_part("the live preview");
  const auto init = impl_->initial_with_weights();
  if (impl_->preview_spring) return;
  require(init->metrics.flipped == 0, "preview", "the initial map has flipped triangles");
  impl_->preview_conn = std::make_unique<Connectivity>(init->disk.mesh.F, init->disk.mesh.n_vertices());
  impl_->preview_map_conn = std::make_unique<Connectivity>(init->mesh.F, init->mesh.n_vertices());
  impl_->make_preview_spring(*init, {});
}

std::shared_ptr<const AssistResult> Project::preview(const RegionSets& sets, double strength) {
  {
    AssistOptions check;
    check.strength = strength;
    check_options(check);  // the strength range of assist()
  }
  const auto t0 = std::chrono::steady_clock::now();
  prepare_preview();
  const auto init = impl_->require_initial();
  const std::vector<Region> labels = map_labels(sets);
  const TriMesh& m = init->mesh;
  if (!impl_->preview_map_conn) impl_->preview_map_conn = std::make_unique<Connectivity>(init->mesh.F, init->mesh.n_vertices());
  const Connectivity& conn = *impl_->preview_map_conn;
  // R_f is constrained: a stroke that changes R_f re-analyses the system, an R_a stroke does not.
  std::vector<int> fixed = fixed_wedges(init->disk.mesh, labels);
  if (fixed != impl_->preview_fixed) impl_->make_preview_spring(*init, std::move(fixed));
  auto r = std::make_shared<AssistResult>();
  const Eigen::VectorXd w = face_weights(m, conn, labels, strength, mesh().n_vertices());
  try {
    r->uv.uv = impl_->preview_spring->run(w);
    r->iterations = impl_->preview_spring->last_iterations();
    r->spring_weights = w;
    if (impl_->preview_spring->last_shortened_steps() > 0)
      r->warnings.push_back("R_f's constraints shortened the spring step to keep every triangle (less density than without R_f)");
  } catch (const SolverFailure& e) {
    if (impl_->preview_fixed.empty()) throw;
    r->warnings.push_back(std::string(e.what()) + "; the descent solver was used instead");
    const DescentResult d = descent_reparameterize(init->disk.mesh, *impl_->preview_conn, init->disk_uv, w, labels);
    r->uv.uv = d.uv;
    r->iterations = d.global_steps + d.sweeps;
  }
  r->uv.F_uv = init->uv.F_uv;
  r->metrics = uv_metrics(m, r->uv);
  r->adjust = region_report(m, r->uv.F_uv, init->uv.uv, r->uv.uv, labels, Region::Adjust);
  r->fixed = region_report(m, r->uv.F_uv, init->uv.uv, r->uv.uv, labels, Region::Fixed);
  r->time_ms = ms_since(t0);
  r->options.solver = AssistSolver::Spring;
  r->options.strength = strength;
  r->options.spring = Impl::preview_options();
  r->regions = sets;
  if (const int both = count_both(sets); both > 0)
    r->warnings.insert(r->warnings.begin(), std::to_string(both) + " face(s) are in both regions; they are fixed");
  std::lock_guard lock(impl_->mutex);
  impl_->assisted[MapSlot::Preview] = r;
  impl_->remeshes.erase(MapSlot::Preview);
  return r;
}

std::shared_ptr<const AssistResult> Project::assisted(MapSlot slot) const {
  std::lock_guard lock(impl_->mutex);
  const auto it = impl_->assisted.find(slot);
  return it == impl_->assisted.end() ? nullptr : it->second;
}

UvMap Project::uv(MapSlot slot) const {
  if (slot == MapSlot::Initial) return impl_->require_initial()->uv;
  const auto a = assisted(slot);
  if (!a) throw InvalidInput(std::string("project: no ") + to_string(slot) + " map yet");
  return a->uv;
}

GridSupport Project::grid_support() const {
  const auto init = impl_->require_initial();
  if (!impl_->parts.empty()) {  // what every part's chart serves: the largest minimum, a common quantum
    GridSupport all;
    all.quantum = 1;
    int square = 0;
    for (size_t p = 0; p < impl_->parts.size(); ++p) {
      if (init->charts.at(p).domain != Domain::Square) continue;  // kept as it is in a remesh
      ++square;
      const GridSupport g = uvbrush::grid_support(impl_->part_maps.at(p)->mesh, impl_->part_maps.at(p)->uv);
      all.min_grid = std::max(all.min_grid, g.min_grid);
      all.max_grid = std::min(all.max_grid, g.max_grid);
      all.quantum = g.quantum == 0 || all.quantum == 0 ? 0 : std::lcm(all.quantum, g.quantum);
      if (all.quantum >= kMaxGrid) all.quantum = 0;
    }
    if (square == 0) throw InvalidInput("project: no part of the mesh is mapped on the square: there is no geometry image to make");
    return all;
  }
  return uvbrush::grid_support(init->mesh, init->uv);
}

std::shared_ptr<const RemeshReport> Project::remesh(MapSlot slot, const RemeshOptions& o, const RegionSets& sets) {
  if (!impl_->parts.empty()) return impl_->remesh_parts(*this, slot, o, sets);
  const auto t0 = std::chrono::steady_clock::now();
  const auto init = impl_->require_initial();
  const std::shared_ptr<const AssistResult> a = slot == MapSlot::Initial ? nullptr : assisted(slot);
  if (slot != MapSlot::Initial && !a) throw InvalidInput(std::string("project: no ") + to_string(slot) + " map yet");
  const UvMap& map_uv = a ? a->uv : init->uv;
  auto progress = [&](const char* stage, double f) {
    if (o.on_progress) o.on_progress(stage, f);
  };
  check_options(o);
  check_remesh_memory(o);
  auto r = std::make_shared<RemeshReport>();
  r->slot = slot;
  r->n = o.grid;
  r->options = o;
  r->options.on_progress = {};
  progress("re-quantization", 0.0);
  RequantizeResult q;
  bool resolved = false;  // a spring map solved again for n (then it is not re-embedded as well)
  // The initial map's re-quantization (a spring map shares its boundary, so both fit or neither).
  const RequantizeResult q0 = a && a->spring_weights.size() == init->mesh.n_faces()
                                  ? requantize_square_map(init->mesh, init->uv, o.grid, o.backend)
                                  : RequantizeResult{};
  if (q0.changed) {
    // A spring map is the spring system's solution for its boundary: solved again, with the same
    // weights, rounds and R_f, on the initial map re-quantised for n, it is the map the spring
    // gives at that size (fandisk creases at n = 45: Hausdorff max 0.1098, as for a map built for
    // 45; re-embedding the 257-map's spring map gave 0.1167, +6.3 %). A re-solve that folds keeps
    // the re-embedding.
    try {
      const TriMesh& disk = init->disk.mesh;
      const Connectivity dconn(disk.F, disk.n_vertices());
      SpringReparameterizer spring(disk, dconn, init->disk.loop, init->weights, q0.uv.uv, a->options.spring,
                                   fixed_wedges(disk, map_labels(a->regions, *init)));
      RequantizeResult again = q0;
      again.uv.uv = spring.run(a->spring_weights, a->iterations);
      if (spring.last_shortened_steps() > 0)
        r->warnings.push_back("R_f's constraints shortened " + std::to_string(spring.last_shortened_steps()) +
                              " step(s) of the spring re-solve for grid " + std::to_string(o.grid) + " to keep every triangle");
      again.max_uv_displacement = (again.uv.uv - map_uv.uv).rowwise().norm().maxCoeff();
      q = std::move(again);
      r->requantized_by = "spring re-solve";
      resolved = true;
    } catch (const SolverFailure& e) {
      r->warnings.push_back(std::string("the spring re-solve for grid ") + std::to_string(o.grid) + " failed (" + e.what() +
                            "); the map was re-embedded instead");
    }
  }
  if (!resolved) {
    q = requantize_square_map(init->mesh, map_uv, o.grid, o.backend);
    if (q.changed) r->requantized_by = "re-embedding";
  }
  r->fit = q.changed ? GridFit::Requantize : GridFit::Exact;
  r->max_uv_displacement = q.max_uv_displacement;
  r->moved_nodes = q.moved_nodes;
  r->time_ms["requantize"] = ms_since(t0);
  auto t1 = std::chrono::steady_clock::now();
  progress("sampling", 0.05);
  r->remesh = remesh_geometry_image(init->mesh, q.uv, o.grid);
  r->check = validate(r->remesh.stitched);
  r->input_genus = impl_->genus;
  r->time_ms["sample"] = ms_since(t1);
  const MeshReport& in = impl_->prepared.report;
  if (!r->check.manifold) {
    r->topology_kept = false;
    r->warnings.push_back("the " + std::to_string(o.grid) + "x" + std::to_string(o.grid) +
                          " remesh is not manifold (the grid is too coarse for some cut-paths): " +
                          (r->check.problems.empty() ? std::string("?") : r->check.problems.front().message));
  } else if (r->check.genus != in.genus || r->check.boundary_loops != in.boundary_loops) {
    r->topology_kept = false;
    r->warnings.push_back("the " + std::to_string(o.grid) + "x" + std::to_string(o.grid) + " remesh has genus " +
                          std::to_string(r->check.genus.value_or(-1)) + " and " + std::to_string(r->check.boundary_loops.value_or(-1)) +
                          " boundary loop(s), the mesh " + std::to_string(in.genus.value_or(-1)) + " and " +
                          std::to_string(in.boundary_loops.value_or(-1)) + " (the grid is too coarse for some cut-paths)");
  }
  if (o.evaluate) {
    t1 = std::chrono::steady_clock::now();
    progress("Hausdorff distance", 0.3);
    HausdorffOptions all = o.hausdorff;
    all.on_progress = [&](double f) { progress("Hausdorff distance", 0.3 + 0.4 * f); };
    r->hausdorff = hausdorff(mesh(), r->remesh.stitched, all);
    const RegionSets painted = prepared_regions(sets);
    r->adjust_faces = static_cast<int>(painted.adjust.size());
    if (!painted.adjust.empty()) {
      progress("Hausdorff distance on R_a", 0.7);
      HausdorffOptions ho = o.hausdorff;
      ho.faces_a = painted.adjust;
      ho.on_progress = [&](double f) { progress("Hausdorff distance on R_a", 0.7 + 0.3 * f); };
      r->hausdorff_adjust = hausdorff(mesh(), r->remesh.stitched, ho);
    }
    r->time_ms["hausdorff"] = ms_since(t1);
  }
  r->time_ms["total"] = ms_since(t0);
  progress("done", 1.0);
  std::lock_guard lock(impl_->mutex);
  if (impl_->initial == init) impl_->remeshes[slot] = r;
  return r;
}

std::shared_ptr<const RemeshReport> Project::last_remesh(MapSlot slot) const {
  std::lock_guard lock(impl_->mutex);
  const auto it = impl_->remeshes.find(slot);
  return it == impl_->remeshes.end() ? nullptr : it->second;
}

std::vector<std::string> Project::warnings() const {
  std::lock_guard lock(impl_->mutex);
  return impl_->warnings;
}

PipelineResult run_pipeline(Project& project, const RegionSets& input_faces, const PipelineOptions& o) {
  const auto t0 = std::chrono::steady_clock::now();
  PipelineResult out;
  out.regions = project.prepared_regions(input_faces, &out.n_both);
  const bool painted = !out.regions.adjust.empty() || !out.regions.fixed.empty();
  const int steps = 1 + (painted ? static_cast<int>(o.solvers.size()) : 0) +
                    static_cast<int>(o.grids.size() * (1 + (painted ? o.solvers.size() : 0)));
  int done = 0;
  auto progress = [&](const std::string& stage) {
    if (o.on_progress) o.on_progress(stage, double(++done) / steps);
  };
  out.initial = project.map(project.seam_options(o.map, input_faces));
  out.initial_maps = 1;
  progress("initial map");
  if (o.map.domain == Domain::Square) {  // every size checked before the assisted maps are spent on it
    const GridSupport g = project.grid_support();
    for (int n : o.grids) {
      if (g.fit(n) == GridFit::TooCoarse)
        throw InvalidInput("grid " + std::to_string(n) + " is too coarse for this cut: the smallest size this map supports is " +
                               std::to_string(g.min_grid),
                           Hint::LargerRemeshGrid);
      RemeshOptions ro = o.remesh;
      ro.grid = n;
      check_remesh_memory(ro);
    }
  }
  std::vector<MapSlot> slots{MapSlot::Initial};
  if (painted)
    for (AssistSolver s : o.solvers) {
      AssistOptions ao = o.assist;
      ao.solver = s;
      out.assisted[slot_of(s)] = project.assist(input_faces, ao);
      slots.push_back(slot_of(s));
      progress(std::string("assisted map (") + (s == AssistSolver::Descent ? "descent" : "spring") + ")");
    }
  if (o.map.domain == Domain::Square)
    for (int n : o.grids)
      for (MapSlot slot : slots) {
        RemeshOptions ro = o.remesh;
        ro.grid = n;
        out.remeshes.push_back(project.remesh(slot, ro, input_faces));
        progress("remesh " + std::to_string(n) + " of the " + to_string(slot) + " map");
      }
  out.time_ms = ms_since(t0);
  return out;
}

}  // namespace uvbrush
