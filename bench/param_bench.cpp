// Our disk parameterizers against CGAL 5.5's fixed-border ones, all on the same square border
// (ours: corners by equal arcs and boundary angle, chord length in between). Every stretch
// figure comes from uvbrush's own metrics.
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <cmath>
#include <iomanip>
#include <iostream>
#include <map>
#include <sstream>
#include <unistd.h>

#include "bench.h"
#include "uvbrush/io/mesh_io.h"
#include "uvbrush/mesh/connectivity.h"
#include "uvbrush/metrics/stretch_metrics.h"
#include "uvbrush/param/boundary.h"
#include "uvbrush/param/disk.h"
#include "uvbrush/param/stretch.h"

#ifdef UVBRUSH_WITH_CGAL
#include <CGAL/Simple_cartesian.h>
#include <CGAL/Surface_mesh.h>
#include <CGAL/Surface_mesh_parameterization/Barycentric_mapping_parameterizer_3.h>
#include <CGAL/Surface_mesh_parameterization/Discrete_authalic_parameterizer_3.h>
#include <CGAL/Surface_mesh_parameterization/Discrete_conformal_map_parameterizer_3.h>
#include <CGAL/Surface_mesh_parameterization/Error_code.h>
#include <CGAL/Surface_mesh_parameterization/IO/File_off.h>
#include <CGAL/Surface_mesh_parameterization/Iterative_authalic_parameterizer_3.h>
#include <CGAL/Surface_mesh_parameterization/Mean_value_coordinates_parameterizer_3.h>
#include <CGAL/Surface_mesh_parameterization/ARAP_parameterizer_3.h>
#include <CGAL/Surface_mesh_parameterization/LSCM_parameterizer_3.h>
#endif
#include "uvbrush/cut/cut_to_disk.h"
#include "uvbrush/pipeline.h"
#include "uvbrush/mesh/validate.h"

namespace uvbrush::bench {
namespace {

struct Row {
  std::string method;
  double ms = 0, l2 = 0, linf = 0;
  int flipped = 0, degenerate = 0;
  std::string note;
};

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

Row measure(const std::string& name, const TriMesh& disk, int repeats, const std::function<Eigen::MatrixX2d()>& run) {
  std::vector<double> times;
  Eigen::MatrixX2d uv;
  for (int r = 0; r < repeats; ++r) {
    const double t0 = now_ms();
    uv = run();
    times.push_back(now_ms() - t0);
  }
  UvMap map{uv, disk.F};
  const UvMetrics m = uv_metrics(disk, map);
  return {name, median(times), m.l2_stretch, m.linf_stretch, m.flipped, m.degenerate_uv, ""};
}

#ifdef UVBRUSH_WITH_CGAL
namespace SMP = CGAL::Surface_mesh_parameterization;
using Kernel = CGAL::Simple_cartesian<double>;
using SurfaceMesh = CGAL::Surface_mesh<Kernel::Point_3>;
using VD = SurfaceMesh::Vertex_index;

// CGAL 5.5's get_error_message() is off by one from code 4 on: our own table.
const char* error_text(SMP::Error_code c) {
  switch (c) {
    case SMP::OK: return "ok";
    case SMP::ERROR_EMPTY_MESH: return "empty mesh";
    case SMP::ERROR_NON_TRIANGULAR_MESH: return "not triangular";
    case SMP::ERROR_NO_TOPOLOGICAL_DISC: return "not a disc";
    case SMP::ERROR_NO_TOPOLOGICAL_BALL: return "not a ball";
    case SMP::ERROR_BORDER_TOO_SHORT: return "border too short";
    case SMP::ERROR_NON_CONVEX_BORDER: return "non-convex border";
    case SMP::ERROR_CANNOT_SOLVE_LINEAR_SYSTEM: return "cannot solve linear system";
    case SMP::ERROR_NO_1_TO_1_MAPPING: return "no one-to-one mapping";
    case SMP::ERROR_WRONG_PARAMETER: return "wrong parameter";
  }
  return "unknown error";
}

/// A CGAL border parameterizer that puts every border vertex where uvbrush's square border does.
struct GivenBorder {
  const Eigen::MatrixX2d* uv = nullptr;  // per vertex (rows of the disk)
  template <typename VertexUVmap, typename VertexIndexMap, typename VertexParameterizedMap>
  SMP::Error_code parameterize(const SurfaceMesh& mesh, SurfaceMesh::Halfedge_index bhd, VertexUVmap uvmap,
                               VertexIndexMap, VertexParameterizedMap vpmap) {
    for (auto h : CGAL::halfedges_around_face(bhd, mesh)) {
      const VD v = mesh.source(h);
      put(uvmap, v, Kernel::Point_2((*uv)(v.idx(), 0), (*uv)(v.idx(), 1)));
      put(vpmap, v, true);
    }
    return SMP::OK;
  }
  bool is_border_convex() const { return true; }
};

SurfaceMesh to_cgal(const TriMesh& m) {
  SurfaceMesh sm;
  for (int v = 0; v < m.n_vertices(); ++v) sm.add_vertex(Kernel::Point_3(m.V(v, 0), m.V(v, 1), m.V(v, 2)));
  for (int f = 0; f < m.n_faces(); ++f) sm.add_face(VD(m.F(f, 0)), VD(m.F(f, 1)), VD(m.F(f, 2)));
  return sm;
}

template <typename Parameterizer, typename Call>
Eigen::MatrixX2d run_cgal(SurfaceMesh& sm, Parameterizer& p, std::string* note, Call call) {
  auto uvmap = sm.add_property_map<VD, Kernel::Point_2>("v:uv", Kernel::Point_2(0, 0)).first;
  auto vpmap = sm.add_property_map<VD, bool>("v:parameterized", false).first;
  SurfaceMesh::Halfedge_index bhd;
  for (auto h : sm.halfedges())
    if (sm.is_border(h)) { bhd = h; break; }
  const SMP::Error_code code = call(sm, p, bhd, uvmap, get(CGAL::vertex_index, sm), vpmap);
  Eigen::MatrixX2d uv(sm.number_of_vertices(), 2);
  for (VD v : sm.vertices()) uv.row(v.idx()) << uvmap[v].x(), uvmap[v].y();
  if (code != SMP::OK) *note = error_text(code);
  return uv;
}
#endif

void print(const std::string& mesh, int F, const std::vector<Row>& rows, const Row& ours) {
  std::cout << "\n" << mesh << " (" << F << " faces), square border\n";
  std::cout << std::left << std::setw(28) << "method" << std::right << std::setw(10) << "ms" << std::setw(10) << "L2"
            << std::setw(11) << "Linf" << std::setw(8) << "flips" << std::setw(8) << "degen" << std::setw(13)
            << "ours/it ms" << std::setw(12) << "ours/it L2" << "  note\n";
  for (const Row& r : rows) {
    // Large stretch (a map with near-degenerate triangles) in scientific notation: the columns stay apart.
    auto num = [](double x, int digits, int width) {
      std::ostringstream o;
      if (std::isfinite(x) && std::abs(x) >= std::pow(10.0, width - digits - 3)) o << std::scientific << std::setprecision(2) << x;
      else o << std::fixed << std::setprecision(digits) << x;
      std::string t = o.str();
      return std::string(static_cast<size_t>(std::max(1, width - static_cast<int>(t.size()))), ' ') + t;
    };
    std::cout << std::left << std::setw(28) << r.method << std::right << std::fixed << std::setprecision(1) << std::setw(10)
              << r.ms << num(r.l2, 4, 10) << num(r.linf, 2, 11)
              << std::setw(8) << r.flipped << std::setw(8) << r.degenerate << std::setprecision(3) << std::setw(13)
              << ours.ms / r.ms << std::setw(12) << ours.l2 / r.l2 << "  " << r.note << "\n";
  }
}

}  // namespace

int param_bench(const std::vector<std::string>& meshes, int repeats) {
  std::cout << "uvbrush-bench param: median of " << repeats << " runs; stretch by uvbrush's metrics; ratio columns = "
            << "uvbrush yoshizawa / this row\n";
  for (const std::string& path : meshes) {
    const io::LoadedMesh in = io::load_mesh(path);
    RepairResult prepared;
    try {
      prepared = prepare_mesh(in.mesh);
    } catch (const std::exception& e) {
      std::cout << "\n" << std::filesystem::path(path).filename().string() << ": skipped (" << e.what() << ")\n";
      continue;
    }
    const Connectivity c0(prepared.mesh.F, prepared.mesh.n_vertices());
    const bool is_disk = c0.is_disk();
    // A mesh that is not a disk is cut by uvbrush's surgery first; every method then maps the
    // same disk (and the fixed-border ones the same square border).
    // For a cut mesh the border is the one `uvbrush param` uses: the geometry-image square
    // boundary of the pipeline's disk (chords split, ALGORITHMS.md 7).
    ParamResult piped;
    if (!is_disk) piped = parameterize(prepared.mesh);
    const Disk d = is_disk ? disk_from_mesh(prepared.mesh, c0) : piped.disk;
    const Connectivity conn(d.mesh.F, d.mesh.n_vertices());
    BoundaryUv border;
    if (is_disk) {
      border = square_boundary(d.mesh, conn, d.loop);
    } else {
      border.uv.resize(static_cast<Eigen::Index>(d.loop.size()), 2);
      for (size_t i = 0; i < d.loop.size(); ++i) border.uv.row(static_cast<Eigen::Index>(i)) = piped.disk_uv.row(d.loop[i]);
    }
    Eigen::MatrixX2d border_per_vertex = Eigen::MatrixX2d::Zero(d.mesh.n_vertices(), 2);
    for (size_t i = 0; i < d.loop.size(); ++i) border_per_vertex.row(d.loop[i]) = border.uv.row(static_cast<Eigen::Index>(i));

    std::vector<Row> rows;
    for (auto [name, kind] : {std::pair{"uvbrush tutte", WeightKind::Tutte}, std::pair{"uvbrush floater", WeightKind::Floater},
                              std::pair{"uvbrush meanvalue", WeightKind::MeanValue}})
      rows.push_back(measure(name, d.mesh, repeats, [&, kind = kind] {
        return minimize_stretch(d.mesh, conn, d.loop, border.uv, {.start = kind, .max_iterations = 0}).uv;
      }));
    int iterations = 0, factorizations = 0;
    Row ours = measure("uvbrush yoshizawa", d.mesh, repeats, [&] {
      const StretchResult r = minimize_stretch(d.mesh, conn, d.loop, border.uv, {});
      iterations = r.rounds;
      factorizations = r.factorizations;
      return r.uv;
    });
    ours.note = std::to_string(iterations) + " rounds, " + std::to_string(factorizations) + " factorisations";
    // One analysis + factorisation + solve of the same system, for the "within 10x" check.
    const Eigen::VectorXd w0 = convex_weights(d.mesh, conn, WeightKind::MeanValue);
    Row single = measure("  one factor+solve", d.mesh, repeats, [&] {
      ConvexMapSolver s(d.mesh, conn, d.loop);
      return s.solve(w0, border.uv);
    });
    single.note = "yoshizawa / this = " + std::to_string(ours.ms / single.ms);
    rows.push_back(ours);
    rows.push_back(single);
    // The same Yoshizawa run on the other sparse LU backends (auto: KLU below 2000 unknowns, the
    // multifrontal LU above).
    for (LuBackend be : {LuBackend::Multifrontal, LuBackend::Umfpack, LuBackend::Klu, LuBackend::EigenLu})
      rows.push_back(measure(std::string("  yoshizawa on ") + to_string(be), d.mesh, repeats, [&, be = be] {
        return minimize_stretch(d.mesh, conn, d.loop, border.uv, {.backend = be}).uv;
      }));
#ifdef UVBRUSH_WITH_CGAL
    using Border = GivenBorder;
    Border b{&border_per_vertex};
    auto add_fixed = [&](const std::string& name, auto tag) {
      using P = decltype(tag);
      std::string note;
      Row r = measure(name, d.mesh, repeats, [&] {
        SurfaceMesh sm = to_cgal(d.mesh);
        P p(b);
        return run_cgal(sm, p, &note, [](SurfaceMesh& m, P& q, auto bhd, auto uvmap, auto vimap, auto vpmap) {
          return q.parameterize(m, bhd, uvmap, vimap, vpmap);
        });
      });
      r.note = note;
      rows.push_back(r);
    };
    add_fixed("CGAL barycentric", SMP::Barycentric_mapping_parameterizer_3<SurfaceMesh, Border>());
    add_fixed("CGAL discrete conformal", SMP::Discrete_conformal_map_parameterizer_3<SurfaceMesh, Border>());
    add_fixed("CGAL discrete authalic", SMP::Discrete_authalic_parameterizer_3<SurfaceMesh, Border>());
    add_fixed("CGAL mean value", SMP::Mean_value_coordinates_parameterizer_3<SurfaceMesh, Border>());
    {
      // Debian's CGAL 5.5 writes last_solve.off into the working folder on every iteration
      // (DEBUG_L0 is defined to 1 in its header): run it inside a temporary folder where that name
      // is a link to /dev/null, so a write costs its formatting and no file system work (whose
      // time varied by +-0.5 ms per 15 writes, more than the cube's whole map).
      const auto cwd = std::filesystem::current_path();
      const auto tmp = std::filesystem::temp_directory_path() / ("uvbrush-bench-" + std::to_string(::getpid()));
      std::filesystem::create_directories(tmp);
      std::filesystem::current_path(tmp);
      std::error_code link_error;
      std::filesystem::create_symlink("/dev/null", "last_solve.off", link_error);  // else a real file
      using P = SMP::Iterative_authalic_parameterizer_3<SurfaceMesh, Border>;
      std::string note;
      // It also prints a line per iteration on std::cout: silence that for the table.
      std::ostringstream sink;
      std::streambuf* saved = std::cout.rdbuf(sink.rdbuf());
      Row r = measure("CGAL iterative authalic", d.mesh, repeats, [&] {
        SurfaceMesh sm = to_cgal(d.mesh);
        P p(b);
        return run_cgal(sm, p, &note, [](SurfaceMesh& m, P& q, auto bhd, auto uvmap, auto vimap, auto vpmap) {
          unsigned int iterations = 15;  // CGAL's default
          return q.parameterize(m, bhd, uvmap, vimap, vpmap, iterations);
        });
      });
      // Time CGAL's debug write alone (same call, same mesh, 15 times; the median of
      // max(repeats, 3) runs) and take it out.
      double write_ms = 0;
      std::vector<double> write_runs;
      for (int run = 0; run < std::max(repeats, 3); ++run) {
        SurfaceMesh sm = to_cgal(d.mesh);
        auto uvmap = sm.add_property_map<VD, Kernel::Point_2>("v:uv", Kernel::Point_2(0.5, 0.5)).first;
        SurfaceMesh::Halfedge_index bhd;
        for (auto h : sm.halfedges())
          if (sm.is_border(h)) { bhd = h; break; }
        const double t0 = now_ms();
        for (int i = 0; i < 15; ++i) {
          std::ofstream out("last_solve.off");
          out.precision(17);
          SMP::IO::output_uvmap_to_off(sm, bhd, uvmap, out);
        }
        write_runs.push_back(now_ms() - t0);
      }
      write_ms = median(write_runs);
      std::cout.rdbuf(saved);
      std::filesystem::current_path(cwd);
      std::filesystem::remove_all(tmp);
      r.note = (note.empty() ? "15 iterations (CGAL default)" : note) + std::string(", incl. its last_solve.off writes");
      Row r2 = r;
      r2.method = "  without the writes";
      r2.ms = std::max(1e-3, r.ms - write_ms);
      r2.note = "minus " + std::to_string(write_ms) + " ms measured for 15 writes";
      rows.push_back(r);
      rows.push_back(r2);
    }
    // Free-border methods on the same disk (their own border: two pinned vertices).
    auto add_free = [&](const std::string& name, auto make) {
      std::string note;
      Row r = measure(name, d.mesh, d.mesh.n_faces() > 50000 ? 1 : repeats, [&] {
        SurfaceMesh sm = to_cgal(d.mesh);
        auto p = make();
        using P = decltype(p);
        return run_cgal(sm, p, &note, [](SurfaceMesh& m, P& q, auto bhd, auto uvmap, auto vimap, auto vpmap) {
          return q.parameterize(m, bhd, uvmap, vimap, vpmap);
        });
      });
      r.note = (note.empty() ? "" : note + ", ") + "free border";
      rows.push_back(r);
    };
    add_free("CGAL LSCM", [] { return SMP::LSCM_parameterizer_3<SurfaceMesh>(); });
    add_free("CGAL ARAP", [] { return SMP::ARAP_parameterizer_3<SurfaceMesh>(); });
#else
    std::cout << "(built without CGAL: no comparison rows)\n";
#endif
    print(std::filesystem::path(path).filename().string() + (is_disk ? "" : " (cut by uvbrush)"), d.mesh.n_faces(), rows, ours);
#ifdef UVBRUSH_WITH_CGAL
    for (const Row& r : rows)
      if (r.method == "  without the writes")
        std::cout << "RATIO " << std::filesystem::path(path).filename().string() << ": yoshizawa vs CGAL iterative authalic: "
                  << std::fixed << std::setprecision(1) << r.ms / ours.ms << "x faster, L2 " << std::setprecision(4) << ours.l2
                  << " vs " << r.l2 << (ours.l2 < r.l2 ? " (lower)" : " (HIGHER)") << (r.flipped ? ", CGAL flips " + std::to_string(r.flipped) : "")
                  << "\n" << std::defaultfloat;
#endif
  }
  return 0;
}

}  // namespace uvbrush::bench
