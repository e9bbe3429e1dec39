// `uvbrush-bench scale`: the pipeline stage by stage on meshes of growing size, with the median
// time of several runs and each stage's peak memory, plus the log-log slope of time vs faces.
//   uvbrush-bench scale [--sizes 10k,100k,1M] [--family torus|armadillo] [--repeats N] [--json]
// torus: generated genus-1 tori with n^2 faces (n = sqrt(size)), a little normal noise so the
// surface is not a surface of revolution; armadillo: ../shared/meshes/armadillo.obj midpoint-
// subdivided until it has at least the size (86k, 345k, 1.38M faces).
#include <fcntl.h>
#include <malloc.h>
#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <map>
#include <random>
#include <sstream>

#include <nlohmann/json.hpp>

#include "bench.h"
#include "uvbrush/io/mesh_io.h"
#include "uvbrush/mesh/connectivity.h"
#include "uvbrush/mesh/generate.h"
#include "uvbrush/mesh/validate.h"
#include "uvbrush/metrics/hausdorff.h"
#include "uvbrush/pipeline.h"
#include "uvbrush/remesh/geometry_image.h"

namespace uvbrush::bench {
namespace {

// Peak RSS since the last reset (Linux: writing 5 to clear_refs resets VmHWM).
void reset_peak() {
  const int fd = ::open("/proc/self/clear_refs", O_WRONLY);  // no O_TRUNC: proc files refuse it
  if (fd >= 0) {
    if (::write(fd, "5", 1) != 1) std::cerr << "uvbrush-bench: cannot reset the peak RSS; peaks are cumulative\n";
    ::close(fd);
  }
}
double peak_mb() {
  std::ifstream f("/proc/self/status");
  std::string line;
  while (std::getline(f, line))
    if (line.rfind("VmHWM:", 0) == 0) return std::stod(line.substr(6)) / 1024.0;
  return 0;
}

long parse_size(std::string s) {
  double mult = 1;
  if (!s.empty() && (s.back() == 'k' || s.back() == 'K')) mult = 1e3, s.pop_back();
  else if (!s.empty() && (s.back() == 'm' || s.back() == 'M')) mult = 1e6, s.pop_back();
  return static_cast<long>(std::stod(s) * mult);
}

TriMesh noisy_torus(long faces) {
  const int n = std::max(10, static_cast<int>(std::lround(std::sqrt(static_cast<double>(faces)))) & ~1);
  TriMesh t = generate_torus(n);
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-0.15, 0.15);
  const double h = 2 * M_PI / n;  // edge length scale
  for (int v = 0; v < t.n_vertices(); ++v) {
    const Eigen::RowVector3d p = t.V.row(v);
    const Eigen::RowVector3d ring(p(0), p(1), 0);
    const Eigen::RowVector3d center = ring.normalized();
    const Eigen::RowVector3d normal = (p - center).normalized();
    t.V.row(v) = p + u(rng) * h * 0.35 * normal;
  }
  return t;
}

struct Stage {
  std::vector<double> ms;
  double peak = 0;
};

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0 : v[v.size() / 2];
}

}  // namespace

int scale_bench(const std::vector<std::string>& args) {
  std::vector<long> sizes{10'000, 100'000, 1'000'000};
  std::string family = "torus";
  int repeats = -1;
  bool as_json = false;
  for (size_t i = 0; i < args.size(); ++i) {
    if (args[i] == "--sizes" && i + 1 < args.size()) {
      sizes.clear();
      std::stringstream s(args[++i]);
      for (std::string x; std::getline(s, x, ',');) sizes.push_back(parse_size(x));
    } else if (args[i] == "--family" && i + 1 < args.size()) {
      family = args[++i];
    } else if (args[i] == "--repeats" && i + 1 < args.size()) {
      repeats = std::max(1, std::stoi(args[++i]));
    } else if (args[i] == "--json") {
      as_json = true;
    } else {
      std::cerr << "usage: uvbrush-bench scale [--sizes 10k,100k,1M] [--family torus|armadillo] [--repeats N] [--json]\n";
      return 2;
    }
  }
  const std::vector<std::string> names{"load",      "validate",  "cut",           "boundary",       "yoshizawa", "spring_first",
                                       "descent10", "newton8",   "remesh512",     "hausdorff",      "spring", "spring_preview"};
  // The pipeline: every stage once (the spring assist's first call included); "spring" and
  // "spring_preview" are the repeated calls of the live preview, not part of it.
  const std::vector<std::string> pipeline{"load", "validate", "cut", "boundary", "yoshizawa", "spring_first", "descent10", "remesh512", "hausdorff"};
  nlohmann::json out = nlohmann::json::array();
  const std::string tmp = (std::filesystem::temp_directory_path() / ("uvbrush-scale-" + std::to_string(::getpid()) + ".obj")).string();
  if (!as_json)
    std::cout << "uvbrush-bench scale (" << family << "): median ms per stage (peak MB of the stage); remesh = 513 x 513 samples (512 intervals)\n";
  for (long size : sizes) {
    TriMesh gen;
    if (family == "armadillo") {
      gen = io::load_mesh(std::string(UVBRUSH_MESH_DIR) + "/armadillo.obj").mesh;
      while (gen.n_faces() < size * 0.8) gen = midpoint_subdivide(gen);
    } else {
      gen = noisy_torus(size);
    }
    io::write_obj(tmp, gen);
    gen = TriMesh{};
    const int reps = repeats > 0 ? repeats : (size >= 500'000 ? 1 : 3);
    std::map<std::string, Stage> st;
    double total_ms = 0;
    int faces = 0;
    double l2 = 0, density = 0, preview_density = 0, hmean = 0;
    for (int r = 0; r < reps; ++r) {
      double t_total = now_ms();
      auto timed = [&](const std::string& name, auto&& f) {
        reset_peak();
        const double t0 = now_ms();
        f();
        st[name].ms.push_back(now_ms() - t0);
        st[name].peak = std::max(st[name].peak, peak_mb());
      };
      io::LoadedMesh in;
      timed("load", [&] { in = io::load_mesh(tmp); });
      RepairResult prepared;
      timed("validate", [&] {
        prepared = prepare_mesh(in.mesh);  // validates; its report is the one `run` and the server show
      });
      const TriMesh& mesh = prepared.mesh;
      faces = mesh.n_faces();
      CutResult cut;
      timed("cut", [&] { cut = cut_to_disk(mesh, Connectivity(mesh.F, mesh.n_vertices())); });
      ParamOptions po;
      po.grid = 513;
      ParamResult p;
      reset_peak();
      p = parameterize(mesh, po, &cut);
      st["boundary"].ms.push_back(p.time_ms.count("boundary") ? p.time_ms.at("boundary") : 0);
      st["yoshizawa"].ms.push_back(p.time_ms.at("setup") + p.time_ms.at("solve"));
      st["yoshizawa"].peak = st["boundary"].peak = std::max(st["yoshizawa"].peak, peak_mb());
      l2 = p.metrics.l2_stretch;
      // R_a: the faces in a ball of 15% of the bounding-box diagonal around vertex 0.
      const double diag = (mesh.V.colwise().maxCoeff() - mesh.V.colwise().minCoeff()).norm();
      RegionSets sets;
      sets.adjust = faces_in_sphere(p.mesh, p.mesh.V.row(0).transpose(), 0.15 * diag);
      const std::vector<Region> labels = region_labels(sets, p.mesh.n_faces());
      const Connectivity conn(p.mesh.F, p.mesh.n_vertices());
      const Eigen::VectorXd w = face_weights(p.mesh, conn, labels, 1.0, mesh.n_vertices());
      const Connectivity dconn(p.disk.mesh.F, p.disk.mesh.n_vertices());
      std::unique_ptr<SpringReparameterizer> spring;
      Eigen::MatrixX2d uv;
      timed("spring_first", [&] {
        spring = std::make_unique<SpringReparameterizer>(p.disk.mesh, dconn, p.disk.loop, p.weights, p.disk_uv);
        uv = spring->run(w);
      });
      timed("spring", [&] { uv = spring->run(w); });
      density = region_report(p.mesh, p.uv.F_uv, p.disk_uv, uv, labels, Region::Adjust).density_after;
      spring.reset();
      {  // the live-preview path of `uvbrush serve`: one re-solve per stroke, after the first call
        SpringOptions one;
        one.max_iterations = 1;
        if (const char* b = std::getenv("UVBRUSH_PREVIEW_BACKEND")) one.backend = parse_lu_backend(b);
        SpringReparameterizer preview(p.disk.mesh, dconn, p.disk.loop, p.weights, p.disk_uv, one);
        // The stroke before: a smaller ball (12% of the diagonal); the timed call is the next
        // stroke, which grows it to 15%: new weights, as in the UI.
        RegionSets before;
        before.adjust = faces_in_sphere(p.mesh, p.mesh.V.row(0).transpose(), 0.12 * diag);
        const Eigen::VectorXd w_before = face_weights(p.mesh, conn, region_labels(before, p.mesh.n_faces()), 1.0, mesh.n_vertices());
        uv = preview.run(w_before);
        timed("spring_preview", [&] { uv = preview.run(w); });
        preview_density = region_report(p.mesh, p.uv.F_uv, p.disk_uv, uv, labels, Region::Adjust).density_after;
      }
      DescentResult d;
      timed("descent10", [&] {
        d = descent_reparameterize(p.disk.mesh, dconn, p.disk_uv, w, labels, {.global_steps = 0, .max_sweeps = 10, .relative_tolerance = 0});
      });
      // The default descent: its Newton steps (not part of the pipeline sum, like the preview).
      timed("newton8", [&] { d = descent_reparameterize(p.disk.mesh, dconn, p.disk_uv, w, labels, {.relative_tolerance = 0}); });
      RemeshResult rm;
      timed("remesh512", [&] { rm = remesh_geometry_image(p.mesh, p.uv, 513); });
      HausdorffResult h;
      timed("hausdorff", [&] { h = hausdorff(mesh, rm.stitched); });
      hmean = h.mean / h.diag;
      total_ms = now_ms() - t_total;
      st["total"].ms.push_back(total_ms);
      double sum = 0;
      for (const auto& n : pipeline) sum += st[n].ms.back();
      st["pipeline"].ms.push_back(sum);
    }
    double peak_all = 0;
    for (auto& [k, s] : st) peak_all = std::max(peak_all, s.peak);
    nlohmann::json row{{"family", family}, {"faces", faces}, {"repeats", reps}, {"L2_stretch", l2}, {"spring_density", density},
                       {"hausdorff_mean_over_diag", hmean}, {"total_ms", median(st["total"].ms)},
                       {"pipeline_ms", median(st["pipeline"].ms)}, {"spring_preview_density", preview_density}, {"peak_mb", peak_all}};
    for (const auto& n : names) row["stages"][n] = {{"ms", median(st[n].ms)}, {"peak_mb", st[n].peak}};
    out.push_back(row);
    if (!as_json) {
      std::cout << "\n" << faces << " faces (" << reps << " run" << (reps > 1 ? "s" : "") << "), L2 " << std::setprecision(4) << l2
                << ", remesh mean H/diag " << std::setprecision(3) << hmean << "\n";
      for (const auto& n : names)
        std::cout << "  " << std::left << std::setw(14) << n << std::right << std::fixed << std::setprecision(1) << std::setw(10)
                  << median(st[n].ms) << " ms" << std::setw(9) << st[n].peak << " MB\n";
      std::cout << "  " << std::left << std::setw(14) << "pipeline" << std::right << std::setw(10) << median(st["pipeline"].ms) << " ms"
                << std::setw(9) << peak_all << " MB peak  (every stage once; spring and spring_preview are the repeated live calls)\n"
                << "  R_a density: converged spring " << std::setprecision(3) << density << ", one-re-solve preview " << preview_density
                << "\n" << std::defaultfloat;
    }
  }
  std::filesystem::remove(tmp);
  // Log-log slope of time vs faces per stage (first to last size).
  if (out.size() >= 2) {
    nlohmann::json slopes;
    const auto& a = out.front();
    const auto& b = out.back();
    const double lf = std::log(b["faces"].get<double>() / a["faces"].get<double>());
    for (const auto& n : names) {
      const double ta = a["stages"][n]["ms"], tb = b["stages"][n]["ms"];
      if (ta > 0 && tb > 0) slopes[n] = std::log(tb / ta) / lf;
    }
    slopes["pipeline"] = std::log(b["pipeline_ms"].get<double>() / a["pipeline_ms"].get<double>()) / lf;
    if (as_json) {
      std::cout << nlohmann::json{{"rows", out}, {"loglog_slope", slopes}}.dump(2) << "\n";
    } else {
      std::cout << "\nlog-log slope of time vs faces (" << a["faces"] << " -> " << b["faces"] << "):";
      for (auto it = slopes.begin(); it != slopes.end(); ++it) std::cout << " " << it.key() << " " << std::setprecision(2) << it.value().get<double>();
      std::cout << "\n";
    }
  } else if (as_json) {
    std::cout << nlohmann::json{{"rows", out}}.dump(2) << "\n";
  }
  return 0;
}

}  // namespace uvbrush::bench
