// Speed of the two re-parameterizations on fandisk with its creases (> 30 degrees) as R_a:
// the spring re-solve after the first call (the live-preview path), 20 descent sweeps alone (the
// thesis's descent and the default before the Newton steps) and the default descent (8 Newton steps).
#include <algorithm>
#include <iomanip>
#include <filesystem>
#include <iostream>

#include "bench.h"
#include "uvbrush/io/mesh_io.h"
#include "uvbrush/mesh/connectivity.h"
#include "uvbrush/pipeline.h"

namespace uvbrush::bench {

int assist_bench(const std::vector<std::string>& meshes, int repeats) {
  std::cout << "uvbrush-bench assist: R_a = faces at edges sharper than 30 degrees; median of " << repeats << " runs\n";
  std::cout << std::left << std::setw(18) << "mesh" << std::right << std::setw(8) << "faces" << std::setw(8) << "R_a"
            << std::setw(14) << "spring ms" << std::setw(16) << "spring 1st ms" << std::setw(16) << "sweeps20 ms"
            << std::setw(12) << "newton8 ms" << std::setw(12) << "dens spring" << std::setw(13) << "dens sweeps" << std::setw(13)
            << "dens newton" << "\n";
  for (const std::string& path : meshes) {
    const io::LoadedMesh in = io::load_mesh(path);
    const ParamResult p = parameterize(in.mesh);
    const Connectivity conn(p.mesh.F, p.mesh.n_vertices());
    RegionSets s;
    s.adjust = faces_at_sharp_edges(p.mesh, conn, 30);
    const std::vector<Region> labels = region_labels(s, p.mesh.n_faces());
    const Eigen::VectorXd w = face_weights(p.mesh, conn, labels, 1.0, in.mesh.n_vertices());
    const Connectivity dconn(p.disk.mesh.F, p.disk.mesh.n_vertices());
    double t0 = now_ms();
    SpringReparameterizer spring(p.disk.mesh, dconn, p.disk.loop, p.weights, p.disk_uv);
    Eigen::MatrixX2d uv = spring.run(w);
    const double first = now_ms() - t0;
    std::vector<double> ts, td;
    for (int r = 0; r < repeats; ++r) {
      t0 = now_ms();
      uv = spring.run(w);
      ts.push_back(now_ms() - t0);
    }
    const double dens_spring = region_report(p.mesh, p.uv.F_uv, p.disk_uv, uv, labels, Region::Adjust).density_after;
    DescentResult d, dn;
    std::vector<double> tn;
    for (int r = 0; r < repeats; ++r) {
      t0 = now_ms();
      d = descent_reparameterize(p.disk.mesh, dconn, p.disk_uv, w, labels, {.global_steps = 0, .max_sweeps = 20, .relative_tolerance = 0});
      td.push_back(now_ms() - t0);
      t0 = now_ms();
      dn = descent_reparameterize(p.disk.mesh, dconn, p.disk_uv, w, labels, {.relative_tolerance = 0});
      tn.push_back(now_ms() - t0);
    }
    const double dens_descent = region_report(p.mesh, p.uv.F_uv, p.disk_uv, d.uv, labels, Region::Adjust).density_after;
    const double dens_newton = region_report(p.mesh, p.uv.F_uv, p.disk_uv, dn.uv, labels, Region::Adjust).density_after;
    std::sort(ts.begin(), ts.end());
    std::sort(td.begin(), td.end());
    std::sort(tn.begin(), tn.end());
    std::cout << std::left << std::setw(18) << std::filesystem::path(path).filename().string() << std::right << std::setw(8)
              << p.mesh.n_faces() << std::setw(8) << s.adjust.size() << std::fixed << std::setprecision(1) << std::setw(14)
              << ts[ts.size() / 2] << std::setw(16) << first << std::setw(16) << td[td.size() / 2] << std::setw(12) << tn[tn.size() / 2]
              << std::setprecision(3) << std::setw(12) << dens_spring << std::setw(13) << dens_descent << std::setw(13) << dens_newton
              << "\n";
  }
  return 0;
}

}  // namespace uvbrush::bench
