// `uvbrush-bench io [--faces N]`: peak memory and time of each mesh reader on one generated torus
// written as OBJ, OFF, ASCII PLY and binary PLY. Each file is read in a fresh child process whose
// peak RSS (VmHWM) over its RSS before the read is the reader's memory; printed per input face
// and as a multiple of the file size.
#include <unistd.h>

#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <sstream>
#include <string>

#include "bench.h"
#include "uvbrush/io/mesh_io.h"
#include "uvbrush/mesh/generate.h"

namespace uvbrush::bench {
namespace {

long status_kb(const char* key) {
  std::ifstream f("/proc/self/status");
  std::string line;
  while (std::getline(f, line))
    if (line.rfind(key, 0) == 0) return std::atol(line.c_str() + std::strlen(key));
  return -1;
}

std::string off_text(const TriMesh& m) {
  std::string s = "OFF\n" + std::to_string(m.n_vertices()) + " " + std::to_string(m.n_faces()) + " 0\n";
  for (int v = 0; v < m.n_vertices(); ++v)
    s += io::format_double(m.V(v, 0)) + " " + io::format_double(m.V(v, 1)) + " " + io::format_double(m.V(v, 2)) + "\n";
  for (int f = 0; f < m.n_faces(); ++f)
    s += "3 " + std::to_string(m.F(f, 0)) + " " + std::to_string(m.F(f, 1)) + " " + std::to_string(m.F(f, 2)) + "\n";
  return s;
}

std::string ply_header(const TriMesh& m, const char* format) {
  return std::string("ply\nformat ") + format + " 1.0\nelement vertex " + std::to_string(m.n_vertices()) +
         "\nproperty double x\nproperty double y\nproperty double z\nelement face " + std::to_string(m.n_faces()) +
         "\nproperty list uchar int vertex_indices\nend_header\n";
}

std::string ply_ascii(const TriMesh& m) {
  std::string s = ply_header(m, "ascii");
  s += off_text(m).substr(off_text(m).find('\n', 4) + 1);  // the OFF body is the ASCII PLY body
  return s;
}

std::string ply_binary(const TriMesh& m) {
  std::string s = ply_header(m, "binary_little_endian");
  for (int v = 0; v < m.n_vertices(); ++v)
    for (int k = 0; k < 3; ++k) s.append(reinterpret_cast<const char*>(&m.V(v, k)), sizeof(double));
  for (int f = 0; f < m.n_faces(); ++f) {
    s += static_cast<char>(3);
    for (int k = 0; k < 3; ++k) {
      const int i = m.F(f, k);
      s.append(reinterpret_cast<const char*>(&i), sizeof i);
    }
  }
  return s;
}

}  // namespace

int io_read(const std::string& file) {
  std::ofstream("/proc/self/clear_refs") << "5";  // resets VmHWM to the current RSS
  const long before = status_kb("VmRSS:");
  const double t0 = now_ms();
  const io::LoadedMesh got = io::load_mesh(file);
  const double t1 = now_ms();
  std::cout << status_kb("VmHWM:") - before << " " << (t1 - t0) / 1000 << " " << got.mesh.n_faces() << "\n";
  return 0;
}

int io_bench(const std::vector<std::string>& args) {
  long faces = 1'000'000;
  for (size_t i = 0; i < args.size(); ++i)
    if (args[i] == "--faces" && i + 1 < args.size()) faces = std::atol(args[++i].c_str());
    else throw std::runtime_error("io: unknown argument '" + args[i] + "' (usage: io [--faces N])");
  int n = 2;
  while (static_cast<long>(n) * n < faces) ++n;  // generate_torus(n) has n^2 faces
  const TriMesh m = generate_torus(n);
  const std::string dir = std::filesystem::temp_directory_path() / ("uvbrush-io-bench-" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  struct Case {
    const char* name;
    std::string file, bytes;
  };
  Case cases[] = {{"OBJ", dir + "/t.obj", io::obj_text(m, nullptr)},
                  {"OFF", dir + "/t.off", off_text(m)},
                  {"PLY ascii", dir + "/t.ply", ply_ascii(m)},
                  {"PLY binary", dir + "/tb.ply", ply_binary(m)}};
  std::cout << "readers on a torus of " << m.n_vertices() << " vertices and " << m.n_faces() << " faces\n"
            << std::left << std::setw(12) << "format" << std::right << std::setw(10) << "file MB" << std::setw(10) << "read s"
            << std::setw(12) << "peak MB" << std::setw(12) << "bytes/face" << std::setw(12) << "x file\n";
  for (Case& c : cases) {
    {
      std::ofstream(c.file, std::ios::binary) << c.bytes;
    }
    const double file_mb = c.bytes.size() / 1048576.0;
    std::string().swap(c.bytes);
    // A fresh process (exec, not only fork: a forked child would reuse its parent's freed heap).
    std::string out;
    {
      const std::string cmd = "/proc/" + std::to_string(::getpid()) + "/exe io-read '" + c.file + "'";
      FILE* p = ::popen(cmd.c_str(), "r");
      if (!p) throw std::runtime_error("popen failed");
      char buf[256];
      while (std::fgets(buf, sizeof buf, p)) out += buf;
      ::pclose(p);
    }
    const char* buf = out.c_str();
    const long len = static_cast<long>(out.size());
    long kb = 0;
    double s = 0;
    int nf = 0;
    if (len <= 0 || std::sscanf(buf, "%ld %lf %d", &kb, &s, &nf) != 3 || nf != m.n_faces())
      throw std::runtime_error(std::string(c.name) + ": the reader failed");
    const double bytes = kb * 1024.0;
    std::cout << std::left << std::setw(12) << c.name << std::right << std::fixed << std::setprecision(1) << std::setw(10) << file_mb
              << std::setprecision(2) << std::setw(10) << s << std::setprecision(1) << std::setw(12) << bytes / 1048576.0
              << std::setprecision(0) << std::setw(12) << bytes / nf << std::setprecision(2) << std::setw(11)
              << bytes / (file_mb * 1048576.0) << "\n";
  }
  std::filesystem::remove_all(dir);
  return 0;
}

}  // namespace uvbrush::bench
