#include "uvbrush/io/mesh_io.h"

#include <fcntl.h>
#include <sys/random.h>
#include <sys/stat.h>

#include <cerrno>

#include <assimp/Importer.hpp>
#include <assimp/postprocess.h>
#include <assimp/scene.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cctype>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>
#include <string_view>
#include <unordered_map>
#include <signal.h>
#include <unistd.h>

#include <csignal>
#include <vector>

#include "uvbrush/errors.h"
#include "uvbrush/io/json.h"

namespace uvbrush::io {
namespace {

std::string lower_ext(const std::string& path) {
  std::string ext = std::filesystem::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return ext.empty() ? ext : ext.substr(1);
}

struct PosKey {
  std::array<double, 3> p;
  bool operator==(const PosKey& o) const { return std::memcmp(p.data(), o.p.data(), sizeof p) == 0; }
};
struct PosHash {
  size_t operator()(const PosKey& k) const {
    size_t h = 1469598103934665603ull;
    const auto* b = reinterpret_cast<const unsigned char*>(k.p.data());
    for (size_t i = 0; i < sizeof k.p; ++i) h = (h ^ b[i]) * 1099511628211ull;
    return h;
  }
};

// Builds the mesh from raw arrays, checking values, welding identical positions.
// `compact`: drop welded rows (an STL is a triangle soup: three rows per triangle, no vertex list
// of the user's to keep).
void finish(LoadedMesh& out, std::vector<double>& pos, std::vector<int>& tri, const std::string& name, bool compact = false) {
  const size_t nv = pos.size() / 3;
  for (size_t v = 0; v < nv; ++v)
    for (int k = 0; k < 3; ++k)
      if (!std::isfinite(pos[3 * v + k]))
        throw IoError(name + ": vertex " + std::to_string(v) + " has a NaN or Inf coordinate");
  if (tri.empty()) throw IoError(name + ": no faces");
  for (size_t i = 0; i < tri.size(); ++i)
    if (tri[i] < 0 || static_cast<size_t>(tri[i]) >= nv)
      throw IoError(name + ": face " + std::to_string(i / 3) + " has vertex index " + std::to_string(tri[i]) +
                    " out of range [0, " + std::to_string(nv) + ")");
  // Position classes: pid[v] = first vertex at v's exact position.
  std::unordered_map<PosKey, int, PosHash> first;
  first.reserve(nv);
  std::vector<int> pid(nv);
  bool any_duplicate = false;
  for (size_t v = 0; v < nv; ++v) {
    PosKey key{{pos[3 * v], pos[3 * v + 1], pos[3 * v + 2]}};
    for (double& c : key.p) if (c == 0) c = 0;  // -0.0 and 0.0 are the same point
    auto [it, inserted] = first.try_emplace(key, static_cast<int>(v));
    pid[v] = it->second;
    any_duplicate = any_duplicate || !inserted;
  }
  // Weld along edges, not points: two open (single-face) edges whose end positions coincide are
  // one seam split by the exporter (UV seams, STL triangle soup), so their ends are merged.
  // Vertices that merely touch at a point (a pinched boundary) are left apart, because merging
  // them would manufacture a non-manifold vertex.
  std::vector<int> parent(nv);
  for (size_t v = 0; v < nv; ++v) parent[v] = static_cast<int>(v);
  auto root = [&](int x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  };
  auto unite = [&](int x, int y) {
    x = root(x), y = root(y);
    if (x != y) parent[std::max(x, y)] = std::min(x, y);  // the earlier vertex survives
  };
  if (any_duplicate) {
    std::vector<std::pair<std::uint64_t, std::pair<int, int>>> edges;  // vertex-index key -> (a, b)
    edges.reserve(tri.size());
    auto key = [](int a, int b) { return std::uint64_t(std::min(a, b)) << 32 | std::uint64_t(std::max(a, b)); };
    for (size_t f = 0; f < tri.size() / 3; ++f)
      for (int k = 0; k < 3; ++k) {
        const int a = tri[3 * f + k], b = tri[3 * f + (k + 1) % 3];
        edges.push_back({key(a, b), {a, b}});
      }
    std::sort(edges.begin(), edges.end());
    std::vector<std::pair<std::uint64_t, std::pair<int, int>>> open;  // position key -> (a, b)
    for (size_t i = 0; i < edges.size();) {
      size_t j = i;
      while (j < edges.size() && edges[j].first == edges[i].first) ++j;
      if (j - i == 1) {
        const auto [a, b] = edges[i].second;
        open.push_back({key(pid[a], pid[b]), {a, b}});
      }
      i = j;
    }
    std::sort(open.begin(), open.end());
    for (size_t i = 0; i < open.size();) {
      size_t j = i;
      while (j < open.size() && open[j].first == open[i].first) ++j;
      // Only a pair is a seam: three or more open edges at one place are sheets a repair split
      // apart (a non-manifold edge), and welding them would make that edge again.
      if (j - i == 2)
      for (size_t k = i + 1; k < j; ++k) {
        const auto [a0, b0] = open[i].second;
        const auto [a1, b1] = open[k].second;
        if (pid[a0] == pid[a1]) unite(a0, a1), unite(b0, b1);
        else unite(a0, b1), unite(b0, a1);
      }
      i = j;
    }
  }
  // The vertex list stays the file's (a weld only changes connectivity): a welded vertex keeps its
  // row, unreferenced, and its faces use the vertex it was welded to.
  std::vector<int> remap(nv);
  std::vector<size_t> kept;
  kept.reserve(nv);
  for (size_t v = 0; v < nv; ++v) {
    const int r = root(static_cast<int>(v));
    if (r == static_cast<int>(v) || !compact) {
      remap[v] = static_cast<int>(kept.size());
      kept.push_back(v);
    }
  }
  for (size_t v = 0; v < nv; ++v) remap[v] = remap[root(static_cast<int>(v))];
  out.welded_vertices = 0;
  for (size_t v = 0; v < nv; ++v) out.welded_vertices += root(static_cast<int>(v)) != static_cast<int>(v);
  out.mesh.V.resize(static_cast<Eigen::Index>(kept.size()), 3);
  for (size_t i = 0; i < kept.size(); ++i)
    for (int k = 0; k < 3; ++k) out.mesh.V(static_cast<Eigen::Index>(i), k) = pos[3 * kept[i] + k];
  out.mesh.F.resize(static_cast<Eigen::Index>(tri.size() / 3), 3);
  for (size_t i = 0; i < tri.size(); ++i) out.mesh.F(static_cast<Eigen::Index>(i / 3), static_cast<int>(i % 3)) = remap[tri[i]];
}

// Per-vertex UVs of a format that splits vertices at seams (glTF, PLY) index the file's vertices;
// after the weld, corners of one welded vertex with equal UVs share one UV row, so the chart is
// connected where the UVs are (a flat-shaded PLY split every vertex per face).
void merge_corner_uvs(const Eigen::MatrixX3i& F, UvMap& uv) {
  std::map<std::tuple<int, double, double>, int> row_of;
  std::vector<Eigen::RowVector2d> rows;
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    for (int k = 0; k < 3; ++k) {
      const int t = uv.F_uv(f, k);
      const auto [it, fresh] = row_of.try_emplace({F(f, k), uv.uv(t, 0), uv.uv(t, 1)}, static_cast<int>(rows.size()));
      if (fresh) rows.push_back(uv.uv.row(t));
      uv.F_uv(f, k) = it->second;
    }
  uv.uv.resize(static_cast<Eigen::Index>(rows.size()), 2);
  for (size_t i = 0; i < rows.size(); ++i) uv.uv.row(static_cast<Eigen::Index>(i)) = rows[i];
}

bool parse_number(const char*& p, const char* end, double* x) {
  while (p < end && (*p == ' ' || *p == '\t' || *p == '\r')) ++p;
  if (p >= end) return false;
  const char* start = p;
  if (*p == '+') ++start, ++p;
  auto [q, ec] = std::from_chars(start, end, *x);
  if (ec == std::errc::result_out_of_range) {  // denormals or 1e400: treat as the limit value
    *x = std::strtod(std::string(start, q).c_str(), nullptr);
  } else if (ec != std::errc()) {
    // nan/inf spellings are caught by from_chars; anything else is a syntax error
    return false;
  }
  p = q;
  return true;
}

}  // namespace

std::string format_double(double x) {
  char buf[64];
  auto [p, ec] = std::to_chars(buf, buf + sizeof buf, x);
  return std::string(buf, p);
}

namespace {

// OBJ statements that carry nothing uvbrush reads (normals, groups, materials, smoothing, free-form
// geometry, display attributes): skipped. Any other statement is an error naming file:line, so a
// damaged line (say "f" followed by a NUL) cannot silently leave a hole.
bool is_known_obj_statement(std::string_view k) {
  static const char* known[] = {"v",     "vt",      "vn",     "vp",        "f",        "l",         "p",    "o",     "g",
                                "s",     "mg",      "usemtl", "mtllib",    "usemap",   "maplib",    "lod",  "bevel", "c_interp",
                                "d_interp", "shadow_obj", "trace_obj", "cstype", "deg", "bmat",  "step", "curv",  "curv2",
                                "surf",  "parm",    "trim",   "hole",      "scrv",     "sp",        "end",  "con",   "call",
                                "csh",   "res"};
  for (const char* x : known)
    if (k == x) return true;
  return false;
}

// Joins "\"-continued lines (legal OBJ) into one, keeping the line count: the backslash and
// newline become spaces and the newline reappears after the joined line.
std::string join_continuations(const std::string& text) {
  if (text.find("\\\n") == std::string::npos && text.find("\\\r\n") == std::string::npos) return text;
  std::string out;
  out.reserve(text.size());
  int pending = 0;
  for (size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (c == '\\' && i + 1 < text.size() && (text[i + 1] == '\n' || (text[i + 1] == '\r' && i + 2 < text.size() && text[i + 2] == '\n'))) {
      out += ' ';
      i += text[i + 1] == '\r' ? 2 : 1;
      ++pending;
      continue;
    }
    out += c;
    if (c == '\n')
      for (; pending > 0; --pending) out += '\n';
  }
  return out;
}

}  // namespace

LoadedMesh parse_obj(const std::string& text_in, const std::string& name) {
  LoadedMesh out;
  out.format = "obj";
  // A UTF-8 byte-order mark is no part of the first statement (it used to swallow the first "v").
  const std::string text = join_continuations(text_in.compare(0, 3, "\xEF\xBB\xBF") == 0 ? text_in.substr(3) : text_in);
  std::vector<double> pos, tex, nor;
  std::vector<int> tri, tri_uv, tri_n;
  bool all_uv = true, any_n = false, any_run = false;
  size_t line_no = 0;
  const char* p = text.data();
  const char* end = p + text.size();
  std::vector<int> fv, ft, fn;
  MeshAttributes& at = out.attributes;
  MeshAttributes::Run run;  // the statements in effect
  int run_index = -1;
  auto rest_of = [](const char* q, const char* eol) {  // a statement's argument, trimmed
    while (q < eol && (*q == ' ' || *q == '\t')) ++q;
    const char* e = eol;
    while (e > q && (e[-1] == ' ' || e[-1] == '\t' || e[-1] == '\r')) --e;
    std::string a(q, static_cast<size_t>(e - q));
    if (const size_t h = a.find('#'); h != std::string::npos) {  // a trailing comment
      a.resize(h);
      while (!a.empty() && (a.back() == ' ' || a.back() == '\t')) a.pop_back();
    }
    return a;
  };
  while (p < end) {
    const char* eol = static_cast<const char*>(std::memchr(p, '\n', static_cast<size_t>(end - p)));
    if (!eol) eol = end;
    ++line_no;
    const char* q = p;
    while (q < eol && (*q == ' ' || *q == '\t')) ++q;
    auto err = [&](const std::string& what) { return IoError(name + ":" + std::to_string(line_no) + ": " + what); };
    if (q + 1 < eol && q[0] == 'v' && (q[1] == ' ' || q[1] == '\t')) {
      q += 2;
      for (int k = 0; k < 3; ++k) {
        double x;
        if (!parse_number(q, eol, &x)) throw err("vertex needs 3 numeric coordinates");
        pos.push_back(x);
      }
    } else if (q + 2 < eol && q[0] == 'v' && q[1] == 't' && (q[2] == ' ' || q[2] == '\t')) {
      q += 3;
      for (int k = 0; k < 2; ++k) {
        double x;
        if (!parse_number(q, eol, &x)) throw err("texture coordinate needs 2 numbers");
        tex.push_back(x);
      }
    } else if (q + 2 < eol && q[0] == 'v' && q[1] == 'n' && (q[2] == ' ' || q[2] == '\t')) {
      q += 3;
      for (int k = 0; k < 3; ++k) {
        double x;
        if (!parse_number(q, eol, &x)) throw err("normal needs 3 numbers");
        nor.push_back(x);
      }
    } else if (q + 1 < eol && q[0] == 'f' && (q[1] == ' ' || q[1] == '\t')) {
      q += 2;
      fv.clear();
      ft.clear();
      fn.clear();
      const long nv = static_cast<long>(pos.size() / 3), nt = static_cast<long>(tex.size() / 2), nn = static_cast<long>(nor.size() / 3);
      while (true) {
        while (q < eol && (*q == ' ' || *q == '\t' || *q == '\r')) ++q;
        if (q >= eol || *q == '#') break;  // a trailing comment ends the face
        long idx[3] = {0, 0, 0};
        bool has[3] = {false, false, false};
        for (int slot = 0; slot < 3; ++slot) {
          if (slot > 0) {
            if (q < eol && *q == '/') ++q; else break;
          }
          if (q < eol && (*q == '-' || (*q >= '0' && *q <= '9'))) {
            auto [r, ec] = std::from_chars(q, eol, idx[slot]);
            if (ec != std::errc()) throw err("bad face index");
            q = r;
            has[slot] = true;
          }
        }
        if (!has[0]) throw err("bad face corner (expected v, v/vt, v//vn or v/vt/vn)");
        if (q < eol && !(*q == ' ' || *q == '\t' || *q == '\r' || *q == '#')) throw err("bad character in face");
        auto resolve = [&](long i, long n, const char* what) -> int {
          const long r = i > 0 ? i - 1 : n + i;
          if (i == 0 || r < 0 || r >= n)
            throw err(std::string(what) + " index " + std::to_string(i) + " out of range (have " + std::to_string(n) + ")");
          return static_cast<int>(r);
        };
        fv.push_back(resolve(idx[0], nv, "vertex"));
        if (has[1]) ft.push_back(resolve(idx[1], nt, "texture"));
        fn.push_back(has[2] ? resolve(idx[2], nn, "normal") : -1);
      }
      if (fv.size() < 3) throw err("face with " + std::to_string(fv.size()) + (fv.size() == 1 ? " vertex" : " vertices") + " (need at least 3)");
      const bool uv_here = ft.size() == fv.size();
      all_uv = all_uv && uv_here;
      if (fv.size() > 3) ++out.polygons_split;
      if (any_run && (run_index < 0 || !(at.runs[run_index] == run))) {
        run_index = static_cast<int>(at.runs.size());
        at.runs.push_back(run);
      }
      for (size_t k = 1; k + 1 < fv.size(); ++k) {
        tri.insert(tri.end(), {fv[0], fv[k], fv[k + 1]});
        if (uv_here) tri_uv.insert(tri_uv.end(), {ft[0], ft[k], ft[k + 1]});
        tri_n.insert(tri_n.end(), {fn[0], fn[k], fn[k + 1]});
        any_n = any_n || fn[0] >= 0 || fn[k] >= 0 || fn[k + 1] >= 0;
        if (any_run) {
          at.face_run.resize(tri.size() / 3 - 1, 0);  // faces before the first statement: run 0 (added below)
          at.face_run.push_back(run_index);
        }
      }
    } else if (q + 1 < eol && (q[0] == 'o' || q[0] == 'g' || q[0] == 's') && (q[1] == ' ' || q[1] == '\t' || q[1] == '\r')) {
      const std::string arg = rest_of(q + 1, eol);
      if (!any_run) {  // faces so far had no statement: they keep an empty run 0
        any_run = true;
        at.runs.push_back({});
        run_index = 0;
        at.face_run.assign(tri.size() / 3, 0);
      }
      (q[0] == 'o' ? run.object : q[0] == 'g' ? run.group : run.smoothing) = arg;
    } else if (eol - q > 6 && std::string_view(q, 6) == "usemtl" && (q[6] == ' ' || q[6] == '\t')) {
      if (!any_run) {
        any_run = true;
        at.runs.push_back({});
        run_index = 0;
        at.face_run.assign(tri.size() / 3, 0);
      }
      run.material = rest_of(q + 6, eol);
    } else if (eol - q > 6 && std::string_view(q, 6) == "mtllib" && (q[6] == ' ' || q[6] == '\t')) {
      at.mtllib.push_back(rest_of(q + 6, eol));
    } else if (q < eol && *q != '#' && *q != '\r') {
      const char* k = q;
      while (k < eol && !(*k == ' ' || *k == '\t' || *k == '\r')) ++k;
      const std::string_view keyword(q, static_cast<size_t>(k - q));
      if (!is_known_obj_statement(keyword)) {
        std::string shown;
        for (char c : keyword.substr(0, 24)) shown += std::isprint(static_cast<unsigned char>(c)) ? c : '?';
        throw err("unknown statement '" + shown + "' (not OBJ)");
      }
    }
    p = eol + 1;
  }
  finish(out, pos, tri, name);
  if (any_n) {
    at.normals.resize(static_cast<Eigen::Index>(nor.size() / 3), 3);
    for (size_t i = 0; i < nor.size() / 3; ++i) {
      Eigen::Vector3d n(nor[3 * i], nor[3 * i + 1], nor[3 * i + 2]);
      if (!n.allFinite()) throw IoError(name + ": normal " + std::to_string(i) + " is NaN or Inf");
      at.normals.row(static_cast<Eigen::Index>(i)) = n.transpose();
    }
    at.F_normal.resize(out.mesh.F.rows(), 3);
    for (size_t i = 0; i < tri_n.size(); ++i) at.F_normal(static_cast<Eigen::Index>(i / 3), static_cast<int>(i % 3)) = tri_n[i];
  }
  if (any_run) at.face_run.resize(static_cast<size_t>(out.mesh.n_faces()), 0);
  if (all_uv && !tex.empty()) {
    UvMap uv;
    uv.uv.resize(static_cast<Eigen::Index>(tex.size() / 2), 2);
    for (size_t i = 0; i < tex.size() / 2; ++i) {
      if (!std::isfinite(tex[2 * i]) || !std::isfinite(tex[2 * i + 1]))
        throw IoError(name + ": texture coordinate " + std::to_string(i) + " is NaN or Inf");
      uv.uv.row(static_cast<Eigen::Index>(i)) << tex[2 * i], tex[2 * i + 1];
    }
    uv.F_uv.resize(out.mesh.F.rows(), 3);
    for (size_t i = 0; i < tri_uv.size(); ++i) uv.F_uv(static_cast<Eigen::Index>(i / 3), static_cast<int>(i % 3)) = tri_uv[i];
    out.uv = std::move(uv);
  }
  return out;
}

namespace {

// A cursor over an OFF text yielding whitespace-separated tokens as views, skipping # comments,
// and the line of each: the reader's memory is the mesh it builds, not a copy of the file as
// tokens (a vector of strings was ~10x the file).
struct OffLexer {
  std::string_view text;
  size_t pos = 0, line = 1, token_line = 1;
  static bool space(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\n'; }
  bool next(std::string_view& tok) {
    while (pos < text.size()) {
      const char c = text[pos];
      if (c == '\n') ++line, ++pos;
      else if (space(c)) ++pos;
      else if (c == '#') { while (pos < text.size() && text[pos] != '\n') ++pos; }
      else break;
    }
    if (pos >= text.size()) return false;
    const size_t b = pos;
    while (pos < text.size() && !space(text[pos]) && text[pos] != '#') ++pos;
    tok = text.substr(b, pos - b);
    token_line = line;
    return true;
  }
  // The rest of line `l` when the cursor is still on it (optional colours after a vertex or face).
  void skip_rest_of(size_t l) {
    if (line == l)
      while (pos < text.size() && text[pos] != '\n') ++pos;
  }
};

}  // namespace

LoadedMesh parse_off(const std::string& text, const std::string& name) {
  LoadedMesh out;
  out.format = "off";
  OffLexer lex{text};
  if (text.compare(0, 3, "\xEF\xBB\xBF") == 0) lex.pos = 3;  // a UTF-8 byte-order mark, as in OBJ
  std::string_view tok;
  auto err = [&](const std::string& what) { return IoError(name + ":" + std::to_string(lex.token_line) + ": " + what); };
  if (!lex.next(tok)) throw IoError(name + ": file is empty");
  const std::string head(tok);
  if (head.size() < 3 || head.compare(head.size() - 3, 3, "OFF") != 0) throw err("missing OFF header");
  if (head != "OFF" && head != "COFF" && head != "NOFF" && head != "CNOFF")
    throw err("unsupported OFF variant '" + head + "'");
  auto next_long = [&](const char* what) {
    if (!lex.next(tok)) throw err(std::string("file ends early, expected ") + what);
    long x = 0;
    auto [r, ec] = std::from_chars(tok.data(), tok.data() + tok.size(), x);
    if (ec != std::errc() || r != tok.data() + tok.size()) throw err(std::string("expected ") + what + ", got '" + std::string(tok) + "'");
    return x;
  };
  auto next_double = [&](const char* what) {
    if (!lex.next(tok)) throw err(std::string("file ends early, expected ") + what);
    const char* p = tok.data();
    double x;
    if (!parse_number(p, tok.data() + tok.size(), &x) || p != tok.data() + tok.size())
      throw err(std::string("expected ") + what + ", got '" + std::string(tok) + "'");
    return x;
  };
  const long nv = next_long("vertex count"), nf = next_long("face count");
  next_long("edge count");
  if (nv < 0 || nf < 0) throw err("negative counts");
  // Each vertex needs at least 3 tokens and each face 4, each token a byte and a separator:
  // counts beyond the bytes left are a truncated or corrupt file, refused before allocating.
  const double tokens = 3.0 * static_cast<double>(nv) + 4.0 * static_cast<double>(nf);
  if (2 * tokens - 1 > static_cast<double>(text.size() - lex.pos))
    throw err("header promises " + std::to_string(nv) + " vertices and " + std::to_string(nf) +
              " faces but the file is too short (truncated?)");
  const bool color = head.find('C') != std::string::npos, normal = head.find('N') != std::string::npos;
  std::vector<double> pos;
  pos.reserve(static_cast<size_t>(nv) * 3);
  for (long v = 0; v < nv; ++v) {
    for (int k = 0; k < 3; ++k) pos.push_back(next_double("vertex coordinate"));
    if (normal) for (int k = 0; k < 3; ++k) next_double("normal");
    if (color) lex.skip_rest_of(lex.token_line);  // colours may be 3 or 4 values
  }
  std::vector<int> tri;
  tri.reserve(static_cast<size_t>(nf) * 3);
  std::vector<int> fv;
  for (long f = 0; f < nf; ++f) {
    const long n = next_long("face size");
    const size_t line = lex.token_line;
    if (n < 3) throw err("face " + std::to_string(f) + " with " + std::to_string(n) + " vertices (need at least 3)");
    if (n > 1000000) throw err("face " + std::to_string(f) + " claims " + std::to_string(n) + " vertices");
    fv.clear();
    for (long k = 0; k < n; ++k) {
      const long i = next_long("vertex index");
      if (i < 0 || i >= nv) throw err("face " + std::to_string(f) + " has vertex index " + std::to_string(i) +
                                      " out of range [0, " + std::to_string(nv) + ")");
      fv.push_back(static_cast<int>(i));
    }
    lex.skip_rest_of(line);  // optional face colour
    if (n > 3) ++out.polygons_split;
    for (size_t k = 1; k + 1 < fv.size(); ++k) tri.insert(tri.end(), {fv[0], fv[k], fv[k + 1]});
  }
  finish(out, pos, tri, name);
  return out;
}

namespace {

// ---- PLY (own reader: ascii, binary little and big endian) --------------------------------------
// Assimp's PLY importer looped, freed memory it never owned and asked for 28 GB on small corrupt
// files (tools/fuzz.sh), so PLY is read here: the header is parsed strictly, every count is
// checked against the bytes left before anything is allocated, and the body is read by type.

enum class PlyType { I8, U8, I16, U16, I32, U32, F32, F64 };

bool ply_type(const std::string& s, PlyType* t) {
  static const std::pair<const char*, PlyType> names[] = {
      {"char", PlyType::I8},   {"int8", PlyType::I8},     {"uchar", PlyType::U8},    {"uint8", PlyType::U8},
      {"short", PlyType::I16}, {"int16", PlyType::I16},   {"ushort", PlyType::U16},  {"uint16", PlyType::U16},
      {"int", PlyType::I32},   {"int32", PlyType::I32},   {"uint", PlyType::U32},    {"uint32", PlyType::U32},
      {"float", PlyType::F32}, {"float32", PlyType::F32}, {"double", PlyType::F64},  {"float64", PlyType::F64}};
  for (const auto& [n, v] : names)
    if (s == n) return *t = v, true;
  return false;
}

int ply_size(PlyType t) {
  switch (t) {
    case PlyType::I8: case PlyType::U8: return 1;
    case PlyType::I16: case PlyType::U16: return 2;
    case PlyType::I32: case PlyType::U32: case PlyType::F32: return 4;
    case PlyType::F64: return 8;
  }
  return 1;
}

struct PlyProperty {
  std::string name;
  bool list = false;
  PlyType count_type = PlyType::U8, type = PlyType::F32;
};

struct PlyElement {
  std::string name;
  std::uint64_t count = 0;
  std::vector<PlyProperty> props;
};

// Reads the body value by value in the file's encoding.
class PlyReader {
 public:
  PlyReader(const std::string& bytes, size_t pos, int format, const std::string& name, int first_line)
      : b_(bytes), p_(pos), format_(format), name_(name), line_(first_line) {}

  double value(PlyType t) {
    if (format_ == 0) return ascii();
    const int n = ply_size(t);
    if (p_ + static_cast<size_t>(n) > b_.size()) throw IoError(name_ + ": PLY body ends early (truncated)");
    unsigned char raw[8];
    std::memcpy(raw, b_.data() + p_, static_cast<size_t>(n));
    p_ += static_cast<size_t>(n);
    if (format_ == 2) std::reverse(raw, raw + n);  // big endian on this little-endian host
    switch (t) {
      case PlyType::I8: { std::int8_t x; std::memcpy(&x, raw, 1); return x; }
      case PlyType::U8: return raw[0];
      case PlyType::I16: { std::int16_t x; std::memcpy(&x, raw, 2); return x; }
      case PlyType::U16: { std::uint16_t x; std::memcpy(&x, raw, 2); return x; }
      case PlyType::I32: { std::int32_t x; std::memcpy(&x, raw, 4); return x; }
      case PlyType::U32: { std::uint32_t x; std::memcpy(&x, raw, 4); return x; }
      case PlyType::F32: { float x; std::memcpy(&x, raw, 4); return x; }
      case PlyType::F64: { double x; std::memcpy(&x, raw, 8); return x; }
    }
    return 0;
  }
  size_t left() const { return b_.size() - p_; }
  int line() const { return line_; }

 private:
  double ascii() {
    const char* end = b_.data() + b_.size();
    const char* q = b_.data() + p_;
    while (q < end && (*q == ' ' || *q == '\t' || *q == '\r' || *q == '\n')) line_ += *q++ == '\n';
    if (q == end) throw IoError(name_ + ": PLY body ends early (truncated)");
    double x;
    const char* start = q;
    if (!parse_number(q, end, &x) || (q < end && !std::isspace(static_cast<unsigned char>(*q))))
      throw IoError(name_ + ":" + std::to_string(line_) + ": PLY body: expected a number, got '" +
                    std::string(start, std::min<size_t>(12, static_cast<size_t>(end - start))) + "'");
    p_ = static_cast<size_t>(q - b_.data());
    return x;
  }
  const std::string& b_;
  size_t p_;
  int format_;  // 0 ascii, 1 binary little endian, 2 binary big endian
  const std::string& name_;
  int line_;
};

}  // namespace

LoadedMesh parse_ply(const std::string& bytes, const std::string& name) {
  if (bytes.empty()) throw IoError(name + ": file is empty");
  const size_t bom = bytes.compare(0, 3, "\xEF\xBB\xBF") == 0 ? 3 : 0;  // a UTF-8 byte-order mark, as in OBJ
  if (bytes.compare(bom, 4, "ply\n") != 0 && bytes.compare(bom, 5, "ply\r\n") != 0) throw IoError(name + ": not a PLY file (no 'ply' magic line)");
  size_t pos = bom;
  int line_no = 0, format = -1;
  std::vector<PlyElement> elements;
  bool ended = false;
  while (pos < bytes.size() && !ended) {
    const size_t nl = bytes.find('\n', pos);
    if (nl == std::string::npos) break;
    std::string line = bytes.substr(pos, nl - pos);
    pos = nl + 1;
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    auto err = [&](const std::string& what) { return IoError(name + ":" + std::to_string(line_no) + ": " + what); };
    std::istringstream ls(line);
    std::vector<std::string> w;
    for (std::string x; ls >> x;) w.push_back(x);
    if (w.empty()) throw err("empty PLY header line");
    if (w[0] == "ply" && line_no == 1) continue;
    if (w[0] == "comment" || w[0] == "obj_info") continue;
    if (w[0] == "end_header") { ended = true; break; }
    if (w[0] == "format") {
      if (w.size() != 3 || w[2] != "1.0") throw err("unsupported PLY format line");
      format = w[1] == "ascii" ? 0 : w[1] == "binary_little_endian" ? 1 : w[1] == "binary_big_endian" ? 2 : -1;
      if (format < 0) throw err("unsupported PLY format '" + w[1] + "'");
    } else if (w[0] == "element") {
      std::uint64_t count = 0;
      if (w.size() != 3) throw err("malformed PLY element line");
      auto [r, ec] = std::from_chars(w[2].data(), w[2].data() + w[2].size(), count);
      if (ec != std::errc() || r != w[2].data() + w[2].size()) throw err("PLY element count '" + w[2] + "' is not a number");
      elements.push_back({w[1], count, {}});
    } else if (w[0] == "property") {
      if (elements.empty()) throw err("PLY property before any element");
      PlyProperty prop;
      if (w.size() == 3 && ply_type(w[1], &prop.type)) {
        prop.name = w[2];
      } else if (w.size() == 5 && w[1] == "list" && ply_type(w[2], &prop.count_type) && ply_type(w[3], &prop.type)) {
        prop.list = true;
        prop.name = w[4];
      } else {
        throw err("malformed PLY property line");
      }
      elements.back().props.push_back(prop);
    } else {
      throw err("unknown PLY header line '" + w[0] + "'");
    }
  }
  if (!ended) throw IoError(name + ": PLY header has no end_header");
  if (format < 0) throw IoError(name + ": PLY header has no format line");
  // Every element needs at least one byte (binary) or one character per property: a count beyond
  // what is left is a truncated or corrupt file, refused before allocating.
  std::uint64_t need = 0;
  for (const PlyElement& e : elements) {
    size_t min_bytes = 0;
    for (const PlyProperty& p : e.props) min_bytes += format == 0 ? 2 : static_cast<size_t>(ply_size(p.list ? p.count_type : p.type));
    if (min_bytes > 0 && e.count > (bytes.size() - pos) / min_bytes + 1)
      throw IoError(name + ": PLY element '" + e.name + "' declares " + std::to_string(e.count) +
                    " entries but the file is too short (truncated or corrupt)");
    need += e.count * min_bytes;
  }
  if (need > bytes.size() - pos + elements.size()) throw IoError(name + ": PLY body is shorter than its header declares (truncated)");
  LoadedMesh out;
  out.format = "ply";
  std::vector<double> vpos, vtex, vnor;
  std::vector<int> tri, fv;
  PlyReader in(bytes, pos, format, name, line_no + 1);
  bool have_vertices = false;
  for (const PlyElement& e : elements) {
    if (e.props.empty()) continue;  // no data in the body, whatever its count (fuzz: 1.4e16 of them)
    if (e.name == "vertex") {
      int ix = -1, iy = -1, iz = -1;
      for (size_t k = 0; k < e.props.size(); ++k) {
        if (e.props[k].list) continue;
        if (e.props[k].name == "x") ix = static_cast<int>(k);
        if (e.props[k].name == "y") iy = static_cast<int>(k);
        if (e.props[k].name == "z") iz = static_cast<int>(k);
      }
      if (ix < 0 || iy < 0 || iz < 0) throw IoError(name + ": PLY vertex element has no x, y and z");
      have_vertices = true;
      vpos.reserve(static_cast<size_t>(e.count) * 3);
    }
    const bool faces = e.name == "face";
    int ilist = -1;
    if (faces) {
      for (size_t k = 0; k < e.props.size(); ++k)
        if (e.props[k].list && (e.props[k].name == "vertex_indices" || e.props[k].name == "vertex_index")) ilist = static_cast<int>(k);
      if (ilist < 0) throw IoError(name + ": PLY face element has no vertex_indices list");
      tri.reserve(static_cast<size_t>(e.count) * 3);
    }
    // slot of a vertex property: 0-2 x y z, 3-4 the UV (s t, u v, texture_u texture_v), 5-7 nx ny nz
    std::vector<int> coord(e.props.size(), -1);
    if (e.name == "vertex") {
      auto index_of = [&](const char* n) {
        for (size_t k = 0; k < e.props.size(); ++k)
          if (!e.props[k].list && e.props[k].name == n) return static_cast<int>(k);
        return -1;
      };
      for (int c = 0; c < 3; ++c) coord[static_cast<size_t>(index_of(c == 0 ? "x" : c == 1 ? "y" : "z"))] = c;
      // a UV is one matched pair of names; normals all three
      for (const auto& [a, b] : {std::pair{"s", "t"}, std::pair{"u", "v"}, std::pair{"texture_u", "texture_v"}, std::pair{"texture_s", "texture_t"}}) {
        const int ia = index_of(a), ib = index_of(b);
        if (ia >= 0 && ib >= 0) {
          coord[static_cast<size_t>(ia)] = 3, coord[static_cast<size_t>(ib)] = 4;
          break;
        }
      }
      const int nx = index_of("nx"), ny = index_of("ny"), nz = index_of("nz");
      if (nx >= 0 && ny >= 0 && nz >= 0) coord[static_cast<size_t>(nx)] = 5, coord[static_cast<size_t>(ny)] = 6, coord[static_cast<size_t>(nz)] = 7;
    }
    const bool vertex_uv = std::count(coord.begin(), coord.end(), 3) == 1, vertex_normal = std::count(coord.begin(), coord.end(), 5) == 1;
    for (std::uint64_t i = 0; i < e.count; ++i) {
      double xyz[8] = {0, 0, 0, 0, 0, 0, 0, 0};
      for (size_t k = 0; k < e.props.size(); ++k) {
        const PlyProperty& p = e.props[k];
        if (!p.list) {
          const double x = in.value(p.type);
          if (coord[k] >= 0) xyz[coord[k]] = x;
          continue;
        }
        const double n = in.value(p.count_type);
        if (!(n >= 0) || n != std::floor(n) || n > static_cast<double>(in.left()) + 1)
          throw IoError(name + ": PLY " + e.name + " " + std::to_string(i) + " has a list of " + io::format_double(n) + " entries");
        if (faces && static_cast<int>(k) == ilist) {
          if (n < 3) throw IoError(name + ": face " + std::to_string(i) + " with " + io::format_double(n) + " vertices (need at least 3)");
          fv.clear();
          for (long j = 0; j < static_cast<long>(n); ++j) {
            const double v = in.value(p.type);
            if (v != std::floor(v) || v < 0 || v > 2147483647.0)
              throw IoError(name + ": face " + std::to_string(i) + " has vertex index " + io::format_double(v));
            fv.push_back(static_cast<int>(v));
          }
          if (fv.size() > 3) ++out.polygons_split;
          for (size_t j = 1; j + 1 < fv.size(); ++j) tri.insert(tri.end(), {fv[0], fv[j], fv[j + 1]});
        } else {
          for (long j = 0; j < static_cast<long>(n); ++j) in.value(p.type);
        }
      }
      if (e.name == "vertex") {
        vpos.insert(vpos.end(), xyz, xyz + 3);
        if (vertex_uv) vtex.insert(vtex.end(), xyz + 3, xyz + 5);
        if (vertex_normal) vnor.insert(vnor.end(), xyz + 5, xyz + 8);
      }
    }
  }
  if (!have_vertices) throw IoError(name + ": PLY file has no vertex element");
  const std::vector<int> corners = tri;  // the file's vertex of each corner, before welding
  finish(out, vpos, tri, name);
  const Eigen::Index nf = out.mesh.F.rows();
  bool finite_uv = !vtex.empty();
  for (double x : vtex) finite_uv = finite_uv && std::isfinite(x);
  if (finite_uv) {  // per-vertex UVs: UV row = the file's vertex
    UvMap uv;
    uv.uv = Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, 2, Eigen::RowMajor>>(vtex.data(), static_cast<Eigen::Index>(vtex.size() / 2), 2);
    uv.F_uv.resize(nf, 3);
    for (size_t i = 0; i < corners.size(); ++i) uv.F_uv(static_cast<Eigen::Index>(i / 3), static_cast<int>(i % 3)) = corners[i];
    merge_corner_uvs(out.mesh.F, uv);
    out.uv = std::move(uv);
  }
  if (!vnor.empty()) {
    MeshAttributes& at = out.attributes;
    at.normals = Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>>(vnor.data(), static_cast<Eigen::Index>(vnor.size() / 3), 3);
    if (!at.normals.allFinite()) throw IoError(name + ": a PLY normal is NaN or Inf");
    at.F_normal.resize(nf, 3);
    for (size_t i = 0; i < corners.size(); ++i) at.F_normal(static_cast<Eigen::Index>(i / 3), static_cast<int>(i % 3)) = corners[i];
  }
  return out;
}

namespace {

// Assimp 5.2 trusts what it is given: on a malformed file it falls back to trying every other
// importer and allocates gigabytes for corrupt glTF binaries (found by tools/fuzz.sh). So each
// format's container is checked here first (PLY, worse still, now has its own reader above).
void check_stl(const std::string& path, const std::string& bytes) {
  const bool ascii = bytes.rfind("solid", 0) == 0 && bytes.find("facet") != std::string::npos;
  if (ascii) return;
  if (bytes.size() < 84) throw IoError(path + ": not an STL file (too short for a binary STL header)");
  std::uint32_t n = 0;
  std::memcpy(&n, bytes.data() + 80, 4);
  if (84 + 50ull * n > bytes.size())
    throw IoError(path + ": not an STL file, or a truncated one (as a binary STL it declares " + std::to_string(n) +
                  " triangles, which take " + std::to_string(84 + 50ull * n) + " bytes; the file has " + std::to_string(bytes.size()) + ")");
}

void check_glb(const std::string& path, const std::string& bytes) {
  auto u32 = [&](size_t at) {
    std::uint32_t x = 0;
    std::memcpy(&x, bytes.data() + at, 4);
    return x;
  };
  if (bytes.size() < 20 || bytes.compare(0, 4, "glTF") != 0) throw IoError(path + ": not a GLB file (no glTF magic)");
  if (u32(4) != 2) throw IoError(path + ": GLB version " + std::to_string(u32(4)) + " (expected 2)");
  if (u32(8) != bytes.size()) throw IoError(path + ": GLB header length " + std::to_string(u32(8)) + " differs from the file size " + std::to_string(bytes.size()));
  const std::uint32_t json_len = u32(12);
  if (bytes.compare(16, 4, "JSON") != 0 || 20ull + json_len > bytes.size()) throw IoError(path + ": GLB has no valid JSON chunk");
  // Depth-limited: Assimp's JSON reader recurses, so deep nesting never reaches it.
  const nlohmann::json j = parse_json_limited(bytes.substr(20, json_len), path + ": GLB JSON chunk");
  // Every declared size must fit in the file: a corrupt count would otherwise be allocated.
  auto small = [&](const nlohmann::json& arr, const char* key) {
    if (!arr.is_array()) return;
    for (const auto& x : arr)
      if (x.is_object() && x.contains(key) && (!x[key].is_number_unsigned() || x[key].get<unsigned long long>() > bytes.size()))
        throw IoError(path + ": GLB declares a " + key + " larger than the file");
  };
  if (!j.is_object()) throw IoError(path + ": GLB JSON chunk is not an object");
  small(j.value("buffers", nlohmann::json()), "byteLength");
  small(j.value("bufferViews", nlohmann::json()), "byteLength");
  small(j.value("accessors", nlohmann::json()), "count");
}

LoadedMesh load_with_assimp(const std::string& path, const std::string& ext, const std::string& bytes) {
  if (ext == "stl") check_stl(path, bytes);
  if (ext == "glb") check_glb(path, bytes);
  Assimp::Importer importer;
  // Only validation: Assimp 5.2's post-processing steps crash on some truncated files (a
  // truncated binary PLY), and we fan-triangulate polygons ourselves.
  const unsigned flags = aiProcess_ValidateDataStructure;
  // A .gltf may reference external buffers, so Assimp reads it from its folder; other formats
  // are parsed from the buffer we already read.
  const aiScene* scene = ext == "gltf" ? importer.ReadFile(path, flags)
                                       : importer.ReadFileFromMemory(bytes.data(), bytes.size(), flags, ext.c_str());
  if (!scene || !scene->mRootNode) {
    std::string why = importer.GetErrorString();
    if (why.empty()) why = "unreadable";
    std::replace(why.begin(), why.end(), '\n', ' ');
    throw IoError(path + ": cannot read " + ext + " file (" + why + ")");
  }
  LoadedMesh out;
  out.format = ext;
  std::vector<double> pos, tex, nor;
  std::vector<int> tri, face_run;
  bool all_uv = true, all_n = true;
  MeshAttributes& at = out.attributes;
  std::function<void(const aiNode*, aiMatrix4x4)> visit = [&](const aiNode* node, aiMatrix4x4 T) {
    T = T * node->mTransformation;
    aiMatrix3x3 N(T);  // normals transform by the inverse transpose
    N.Inverse().Transpose();
    for (unsigned i = 0; i < node->mNumMeshes; ++i) {
      const aiMesh* m = scene->mMeshes[node->mMeshes[i]];
      const int base = static_cast<int>(pos.size() / 3);
      const bool has_uv = m->HasTextureCoords(0), has_n = m->HasNormals();
      all_uv = all_uv && has_uv;
      all_n = all_n && has_n;
      for (unsigned v = 0; v < m->mNumVertices; ++v) {
        const aiVector3D p = T * m->mVertices[v];
        pos.insert(pos.end(), {double(p.x), double(p.y), double(p.z)});
        // Assimp gives UVs with the origin at the bottom left (it flips glTF's t), as OBJ's vt
        if (has_uv) tex.insert(tex.end(), {double(m->mTextureCoords[0][v].x), double(m->mTextureCoords[0][v].y)});
        else tex.insert(tex.end(), {0.0, 0.0});
        if (has_n) {
          aiVector3D n = N * m->mNormals[v];
          n.Normalize();
          nor.insert(nor.end(), {double(n.x), double(n.y), double(n.z)});
        } else {
          nor.insert(nor.end(), {0.0, 0.0, 1.0});
        }
      }
      MeshAttributes::Run run;
      if (ext != "stl") {
        run.object = node->mName.length ? node->mName.C_Str() : m->mName.C_Str();
        if (m->mMaterialIndex < scene->mNumMaterials) {
          aiString mat;
          if (scene->mMaterials[m->mMaterialIndex]->Get(AI_MATKEY_NAME, mat) == AI_SUCCESS) run.material = mat.C_Str();
        }
      }
      int run_index = -1;
      for (size_t r = 0; r < at.runs.size() && run_index < 0; ++r)
        if (at.runs[r] == run) run_index = static_cast<int>(r);
      if (run_index < 0) run_index = static_cast<int>(at.runs.size()), at.runs.push_back(run);
      for (unsigned f = 0; f < m->mNumFaces; ++f) {
        const aiFace& face = m->mFaces[f];
        if (face.mNumIndices < 3) continue;  // points and lines carry no surface
        if (face.mNumIndices > 3) ++out.polygons_split;
        for (unsigned k = 1; k + 1 < face.mNumIndices; ++k) {
          tri.insert(tri.end(), {base + int(face.mIndices[0]), base + int(face.mIndices[k]), base + int(face.mIndices[k + 1])});
          face_run.push_back(run_index);
        }
      }
    }
    for (unsigned c = 0; c < node->mNumChildren; ++c) visit(node->mChildren[c], T);
  };
  visit(scene->mRootNode, aiMatrix4x4());
  const std::vector<int> corners = tri;  // the file's vertex of each corner, before welding
  finish(out, pos, tri, path, ext == "stl");
  if (ext == "stl") {
    at = {};
    return out;
  }
  const Eigen::Index nf = out.mesh.F.rows();
  for (size_t i = 0; i < tex.size(); ++i)
    if (!std::isfinite(tex[i])) all_uv = false;
  if (all_uv && !tex.empty()) {  // one UV row per file vertex, corners index them
    UvMap uv;
    uv.uv.resize(static_cast<Eigen::Index>(tex.size() / 2), 2);
    for (size_t i = 0; i < tex.size() / 2; ++i) uv.uv.row(static_cast<Eigen::Index>(i)) << tex[2 * i], tex[2 * i + 1];
    uv.F_uv.resize(nf, 3);
    for (size_t i = 0; i < corners.size(); ++i) uv.F_uv(static_cast<Eigen::Index>(i / 3), static_cast<int>(i % 3)) = corners[i];
    merge_corner_uvs(out.mesh.F, uv);
    out.uv = std::move(uv);
  }
  if (all_n && !nor.empty()) {
    at.normals.resize(static_cast<Eigen::Index>(nor.size() / 3), 3);
    for (size_t i = 0; i < nor.size() / 3; ++i) {
      Eigen::RowVector3d n(nor[3 * i], nor[3 * i + 1], nor[3 * i + 2]);
      at.normals.row(static_cast<Eigen::Index>(i)) = n.allFinite() ? n : Eigen::RowVector3d(0, 0, 1);
    }
    at.F_normal.resize(nf, 3);
    for (size_t i = 0; i < corners.size(); ++i) at.F_normal(static_cast<Eigen::Index>(i / 3), static_cast<int>(i % 3)) = corners[i];
  }
  if (at.runs.size() > 1 || (at.runs.size() == 1 && !(at.runs[0] == MeshAttributes::Run{}))) at.face_run = std::move(face_run);
  else at.runs.clear();
  return out;
}

}  // namespace

LoadedMesh parse_with_assimp(const std::string& bytes, const std::string& ext, const std::string& name) {
  if (ext != "stl" && ext != "glb") throw IoError(name + ": parse_with_assimp takes stl or glb (PLY has its own reader)");
  if (bytes.empty()) throw IoError(name + ": file is empty");
  return load_with_assimp(name, ext, bytes);
}

LoadedMesh load_mesh_bytes(const std::string& bytes, const std::string& name) {
  const std::string ext = lower_ext(name);
  static const char* known[] = {"obj", "off", "ply", "stl", "glb"};
  if (std::find(std::begin(known), std::end(known), ext) == std::end(known))
    throw IoError(name + ": unknown mesh format '." + ext + "' (expected .obj, .off, .ply, .stl or .glb; a .gltf needs its folder)");
  if (bytes.empty()) throw IoError(name + ": file is empty");
  if (ext == "obj") return parse_obj(bytes, name);
  if (ext == "off") return parse_off(bytes, name);
  if (ext == "ply") return parse_ply(bytes, name);
  return load_with_assimp(name, ext, bytes);
}

long announced_faces(const std::string& bytes, const std::string& name) {
  const std::string ext = lower_ext(name);
  if (ext == "obj") {
    long n = 0;
    const char* p = bytes.data();
    const char* end = p + bytes.size();
    for (const char* line = p; line < end;) {
      while (line < end && (*line == ' ' || *line == '\t')) ++line;
      if (line + 1 < end && line[0] == 'f' && (line[1] == ' ' || line[1] == '\t')) ++n;
      const void* nl = std::memchr(line, '\n', static_cast<size_t>(end - line));
      line = nl ? static_cast<const char*>(nl) + 1 : end;
    }
    return n;
  }
  if (ext == "off") {
    OffLexer lex{bytes};
    std::string_view tok;
    long nv = 0, nf = -1;
    if (!lex.next(tok) || !lex.next(tok) || std::from_chars(tok.data(), tok.data() + tok.size(), nv).ec != std::errc()) return -1;
    if (!lex.next(tok) || std::from_chars(tok.data(), tok.data() + tok.size(), nf).ec != std::errc()) return -1;
    return nf;
  }
  if (ext == "ply") {
    const size_t end = bytes.find("end_header");
    if (end == std::string::npos) return -1;
    const size_t at = bytes.rfind("element face ", end);
    if (at == std::string::npos) return -1;
    long nf = -1;
    const char* b = bytes.data() + at + 13;
    std::from_chars(b, bytes.data() + end, nf);
    return nf;
  }
  if (ext == "stl" && bytes.size() >= 84 && bytes.compare(0, 5, "solid") != 0) {
    std::uint32_t n = 0;
    std::memcpy(&n, bytes.data() + 80, 4);
    return static_cast<long>(n);
  }
  return -1;
}

namespace {
// stat() follows links: a loop is ELOOP, and a FIFO (blocks forever), a device (/dev/zero never
// ends) or a socket is refused before anything is read.
void check_input_path(const std::string& path) {
  struct stat st{};
  if (::stat(path.c_str(), &st) != 0) {
    if (errno == ELOOP) throw IoError(path + ": symbolic link loop");
    if (errno == ENOENT) {
      struct stat lst{};
      if (::lstat(path.c_str(), &lst) == 0) throw IoError(path + ": dangling symbolic link");
      throw IoError(path + ": file not found");
    }
    throw IoError(path + ": cannot open file (" + std::strerror(errno) + ")");
  }
  if (S_ISDIR(st.st_mode)) throw IoError(path + ": is a directory, not a file");
  if (!S_ISREG(st.st_mode))
    throw IoError(path + ": not a regular file (" + (S_ISFIFO(st.st_mode) ? "a FIFO" : S_ISSOCK(st.st_mode) ? "a socket" : "a device") +
                  "): uvbrush reads files");
}
}  // namespace

std::string read_input_file(const std::string& path) {
  check_input_path(path);
  struct stat st{};
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NONBLOCK);
  if (fd < 0) throw IoError(path + ": cannot open file (" + std::strerror(errno) + ")");
  struct Closer {
    int fd;
    ~Closer() { ::close(fd); }
  } closer{fd};
  if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) throw IoError(path + ": not a regular file: uvbrush reads files");
  std::string out(static_cast<std::size_t>(st.st_size), '\0');
  std::size_t got = 0;
  while (got < out.size()) {  // at most the size the file had when opened (a growing file is cut there)
    const ssize_t n = ::read(fd, out.data() + got, out.size() - got);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) throw IoError(path + ": read error (" + std::strerror(errno) + ")");
    if (n == 0) break;
    got += static_cast<std::size_t>(n);
  }
  out.resize(got);
  return out;
}

LoadedMesh load_mesh(const std::string& path) {
  check_input_path(path);  // a device or a FIFO is named as such, whatever its name
  const std::string ext = lower_ext(path);
  static const char* known[] = {"obj", "off", "ply", "stl", "gltf", "glb"};
  if (std::find(std::begin(known), std::end(known), ext) == std::end(known))
    throw IoError(path + ": unknown mesh format '." + ext + "' (expected .obj, .off, .ply, .stl, .gltf or .glb)");
  const std::string bytes = read_input_file(path);
  if (bytes.empty()) throw IoError(path + ": file is empty");
  if (ext == "gltf") {
    check_json_depth(bytes, path);  // (Assimp's JSON reader recurses: deep nesting stops here)
    return load_with_assimp(path, ext, bytes);
  }
  return load_mesh_bytes(bytes, path);
}

namespace {

// The temporary file being written, for the signal handler (async-signal-safe: a fixed buffer).
char g_tmp_path[4096] = {0};
volatile std::sig_atomic_t g_tmp_active = 0;

extern "C" void interrupt_handler(int sig) {
  if (g_tmp_active) ::unlink(g_tmp_path);
  ::_exit(sig == SIGINT ? 130 : 143);
}

}  // namespace

void install_interrupt_cleanup() {
  struct sigaction sa {};
  sa.sa_handler = interrupt_handler;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
}

void require_output_folder(const std::string& path) {
  namespace fs = std::filesystem;
  const fs::path target(path);
  const fs::path dir = target.has_parent_path() ? target.parent_path() : fs::path(".");
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) throw IoError(path + ": folder " + dir.string() + " does not exist");
  if (fs::is_directory(target, ec)) throw IoError(path + ": is a directory");
  // What write_file_atomic() would refuse, said before a long computation (status follows links).
  const fs::file_status st = fs::status(target, ec);
  if (fs::exists(st) && !fs::is_regular_file(st)) throw IoError(path + ": not a regular file (refusing to replace it)");
}

void write_file_atomic(const std::string& path, const std::string& content) {
  namespace fs = std::filesystem;
  require_output_folder(path);
  std::error_code ec;
  // A symlinked output writes its target (atomically, beside the target); anything that exists and
  // is not a regular file (a device, a FIFO, a socket) is refused rather than replaced.
  fs::path target(path);
  for (int hops = 0; fs::is_symlink(fs::symlink_status(target, ec)); ++hops) {
    if (hops >= 40) throw IoError(path + ": too many levels of symbolic links");
    const fs::path to = fs::read_symlink(target, ec);
    if (ec) throw IoError(path + ": cannot read the symbolic link");
    target = to.is_absolute() ? to : target.parent_path() / to;  // a dangling link: its target is made
  }
  if (target != fs::path(path)) require_output_folder(target.string());
  const fs::file_status st = fs::status(target, ec);
  if (fs::exists(st) && !fs::is_regular_file(st)) throw IoError(path + ": not a regular file (refusing to replace it)");
  const fs::path dir = target.has_parent_path() ? target.parent_path() : fs::path(".");
  // A random name beside the target, never one a planted link could take over.
  auto random_tmp_name = [&] {
    unsigned char r[8];
    if (::getrandom(r, sizeof r, 0) != static_cast<ssize_t>(sizeof r)) throw IoError(path + ": no random bytes for a temporary name");
    char hex[17];
    for (int i = 0; i < 8; ++i) std::snprintf(hex + 2 * i, 3, "%02x", r[i]);
    return dir / ("." + target.filename().string() + ".tmp." + hex);
  };
  // The content goes first into an unnamed file (O_TMPFILE): a SIGKILL or a crash while it is
  // written leaves nothing behind. It gets a name only once complete and on disk, for the rename.
  // Where the file system has no O_TMPFILE, a named file created exclusively (O_EXCL|O_NOFOLLOW).
  fs::path tmp;
  // (Its name comes through /proc/self/fd: without /proc, the named file.)
  int fd = ::access("/proc/self/fd", X_OK) == 0 ? ::open(dir.c_str(), O_TMPFILE | O_WRONLY | O_CLOEXEC, 0666) : -1;  // umask applies
  const bool unnamed = fd >= 0;
  for (int attempt = 0; attempt < 16 && fd < 0; ++attempt) {
    tmp = random_tmp_name();
    fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_NOFOLLOW | O_CLOEXEC, 0666);
    if (fd < 0 && errno != EEXIST) throw IoError(path + ": cannot create " + tmp.string() + " (" + std::strerror(errno) + ")");
  }
  if (fd < 0) throw IoError(path + ": cannot create a temporary file beside it");
  struct Clear {
    ~Clear() { g_tmp_active = 0; }
  } clear;
  auto track = [&] {  // for the SIGINT/SIGTERM handler
    const std::string tmp_s = tmp.string();
    if (tmp_s.size() < sizeof g_tmp_path) {
      g_tmp_active = 0;
      std::memcpy(g_tmp_path, tmp_s.c_str(), tmp_s.size() + 1);
      g_tmp_active = 1;
    }
  };
  if (!unnamed) track();
  auto fail = [&](const std::string& why) {
    ::close(fd);
    if (!tmp.empty()) fs::remove(tmp, ec);
    throw IoError(path + ": " + why);
  };
  const char* p = content.data();
  std::size_t left = content.size();
  while (left > 0) {
    const ssize_t n = ::write(fd, p, left);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) fail("write failed (disk full?)");
    p += n;
    left -= static_cast<std::size_t>(n);
  }
  // On disk before the rename, so that a crash of the machine cannot leave an empty file behind a
  // complete name (a batch's finished-marker lists files written this way).
  if (::fdatasync(fd) != 0 && errno != EINVAL && errno != EROFS) fail(std::string("write failed (") + std::strerror(errno) + ")");
  if (unnamed) {
    const std::string self = "/proc/self/fd/" + std::to_string(fd);
    for (int attempt = 0; attempt < 16; ++attempt) {
      tmp = random_tmp_name();
      if (::linkat(AT_FDCWD, self.c_str(), AT_FDCWD, tmp.c_str(), AT_SYMLINK_FOLLOW) == 0) break;
      if (errno != EEXIST) {
        tmp.clear();
        fail(std::string("cannot name the temporary file (") + std::strerror(errno) + ")");
      }
      tmp.clear();
    }
    if (tmp.empty()) fail("cannot name the temporary file beside it");
    track();
  }
  if (::close(fd) != 0) {
    fs::remove(tmp, ec);
    throw IoError(path + ": write failed (disk full?)");
  }
  fs::rename(tmp, target, ec);
  if (ec) {
    fs::remove(tmp, ec);
    throw IoError(path + ": cannot rename temporary file into place");
  }
}

MeshAttributes attributes_for(const MeshAttributes& in, const TriMesh& input_mesh, const TriMesh& mesh,
                              const std::vector<int>& input_face, const std::vector<int>& input_vertex) {
  MeshAttributes out;
  out.mtllib = in.mtllib;
  out.runs = in.runs;
  const int nf = mesh.n_faces();
  if (static_cast<int>(input_face.size()) != nf) throw InvalidInput("attributes: need the input face of every face");
  if (!in.face_run.empty()) {
    out.face_run.resize(static_cast<size_t>(nf));
    for (int f = 0; f < nf; ++f) out.face_run[f] = in.face_run.at(static_cast<size_t>(input_face[f]));
  }
  if (in.F_normal.size() == 0) return out;
  out.normals = in.normals;
  out.F_normal.resize(nf, 3);
  std::vector<Eigen::RowVector3d> added;
  for (int f = 0; f < nf; ++f) {
    const int g = input_face[f];
    for (int k = 0; k < 3; ++k) {
      const int v = mesh.F(f, k), src = v < static_cast<int>(input_vertex.size()) ? input_vertex[v] : -1;
      int n = -1;
      for (int j = 0; j < 3 && n < 0; ++j)
        if (src >= 0 && input_mesh.F(g, j) == src) n = in.F_normal(g, j);
      if (n < 0) {  // a new vertex (or a corner the input gave no normal): the face's mean normal
        Eigen::RowVector3d m = Eigen::RowVector3d::Zero();
        for (int j = 0; j < 3; ++j)
          if (in.F_normal(g, j) >= 0) m += in.normals.row(in.F_normal(g, j));
        if (!(m.norm() > 0)) {
          const Eigen::RowVector3d a = input_mesh.V.row(input_mesh.F(g, 0)), b = input_mesh.V.row(input_mesh.F(g, 1)),
                                   c = input_mesh.V.row(input_mesh.F(g, 2));
          m = (b - a).cross(c - a);
        }
        m = m.norm() > 0 ? Eigen::RowVector3d(m.normalized()) : Eigen::RowVector3d(0, 0, 1);
        n = static_cast<int>(in.normals.rows() + static_cast<Eigen::Index>(added.size()));
        added.push_back(m);
      }
      out.F_normal(f, k) = n;
    }
  }
  if (!added.empty()) {
    out.normals.conservativeResize(in.normals.rows() + static_cast<Eigen::Index>(added.size()), 3);
    for (size_t i = 0; i < added.size(); ++i) out.normals.row(in.normals.rows() + static_cast<Eigen::Index>(i)) = added[i];
  }
  return out;
}

std::string obj_text(const TriMesh& mesh, const UvMap* uv, const MeshAttributes* at) {
  // Never write a file that cannot be read back.
  if (!mesh.V.allFinite()) throw InvalidInput("obj: a vertex has a NaN or Inf coordinate");
  if (mesh.F.size() > 0 && (mesh.F.minCoeff() < 0 || mesh.F.maxCoeff() >= mesh.n_vertices()))
    throw InvalidInput("obj: a face names a vertex outside [0, " + std::to_string(mesh.n_vertices()) + ")");
  if (uv && (uv->F_uv.rows() != mesh.F.rows() || !uv->uv.allFinite() ||
             (uv->F_uv.size() > 0 && (uv->F_uv.minCoeff() < 0 || uv->F_uv.maxCoeff() >= uv->uv.rows()))))
    throw InvalidInput("obj: the UV faces do not match the faces, name a UV row out of range, or a UV is not finite");
  const bool normals = at && at->F_normal.size() > 0;
  if (normals && (at->F_normal.rows() != mesh.F.rows() || !at->normals.allFinite() || at->F_normal.maxCoeff() >= at->normals.rows()))
    throw InvalidInput("obj: the normal faces do not match the faces or name a normal out of range");
  const bool runs = at && !at->face_run.empty();
  if (runs && static_cast<int>(at->face_run.size()) != mesh.n_faces())
    throw InvalidInput("obj: the face runs do not match the faces");
  std::string s;
  s.reserve(static_cast<size_t>(mesh.n_vertices()) * 60 + static_cast<size_t>(mesh.n_faces()) * 40);
  s += "# uvbrush\n";
  if (at)
    for (const std::string& lib : at->mtllib) s += "mtllib " + lib + "\n";
  for (int v = 0; v < mesh.n_vertices(); ++v)
    s += "v " + format_double(mesh.V(v, 0)) + " " + format_double(mesh.V(v, 1)) + " " + format_double(mesh.V(v, 2)) + "\n";
  if (uv)
    for (Eigen::Index t = 0; t < uv->uv.rows(); ++t)
      s += "vt " + format_double(uv->uv(t, 0)) + " " + format_double(uv->uv(t, 1)) + "\n";
  if (normals)
    for (Eigen::Index n = 0; n < at->normals.rows(); ++n)
      s += "vn " + format_double(at->normals(n, 0)) + " " + format_double(at->normals(n, 1)) + " " + format_double(at->normals(n, 2)) + "\n";
  // With statements, faces are written run by run in the order the runs first appear (stable): a
  // face that vertex insertion appended goes with its input face's object, not after the last one.
  std::vector<int> order(static_cast<size_t>(mesh.n_faces()));
  for (int f = 0; f < mesh.n_faces(); ++f) order[f] = f;
  bool any_group = false, any_smoothing = false;
  if (runs) {
    std::vector<int> rank(at->runs.size(), -1);
    int next = 0;
    for (int f = 0; f < mesh.n_faces(); ++f)
      if (int& r = rank.at(static_cast<size_t>(at->face_run[f])); r < 0) r = next++;
    std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return rank[at->face_run[a]] < rank[at->face_run[b]]; });
    for (const MeshAttributes::Run& r : at->runs) any_group = any_group || !r.group.empty(), any_smoothing = any_smoothing || !r.smoothing.empty();
  }
  MeshAttributes::Run now;
  for (int i = 0; i < mesh.n_faces(); ++i) {
    const int f = order[i];
    if (runs) {  // the statements that change at this face
      const MeshAttributes::Run& r = at->runs.at(static_cast<size_t>(at->face_run[f]));
      const bool first = i == 0;
      if ((first || r.object != now.object) && !r.object.empty()) s += "o " + r.object + "\n";
      if (any_group && (first || r.group != now.group || r.object != now.object)) s += "g " + (r.group.empty() ? std::string("default") : r.group) + "\n";
      if ((first || r.material != now.material) && !r.material.empty()) s += "usemtl " + r.material + "\n";
      if (any_smoothing && (first || r.smoothing != now.smoothing)) s += "s " + (r.smoothing.empty() ? std::string("off") : r.smoothing) + "\n";
      now = r;
    }
    s += "f";
    for (int k = 0; k < 3; ++k) {
      s += " " + std::to_string(mesh.F(f, k) + 1);
      const int n = normals ? at->F_normal(f, k) : -1;
      if (uv) s += "/" + std::to_string(uv->F_uv(f, k) + 1);
      else if (n >= 0) s += "/";
      if (n >= 0) s += "/" + std::to_string(n + 1);
    }
    s += "\n";
  }
  return s;
}

void write_obj(const std::string& path, const TriMesh& mesh, const UvMap* uv) {
  write_file_atomic(path, obj_text(mesh, uv));
}

std::string mesh_format_of(const std::string& path) { return lower_ext(path); }

void write_ply_face_colors(const std::string& path, const TriMesh& mesh, const Eigen::MatrixX3i& colors) {
  if (colors.rows() != mesh.F.rows()) throw InvalidInput("write_ply_face_colors: need one colour per face");
  std::string s = "ply\nformat ascii 1.0\nelement vertex " + std::to_string(mesh.n_vertices()) +
                  "\nproperty double x\nproperty double y\nproperty double z\nelement face " +
                  std::to_string(mesh.n_faces()) +
                  "\nproperty list uchar int vertex_indices\nproperty uchar red\nproperty uchar green\nproperty uchar blue\nend_header\n";
  for (int v = 0; v < mesh.n_vertices(); ++v)
    s += format_double(mesh.V(v, 0)) + " " + format_double(mesh.V(v, 1)) + " " + format_double(mesh.V(v, 2)) + "\n";
  for (int f = 0; f < mesh.n_faces(); ++f) {
    s += "3 " + std::to_string(mesh.F(f, 0)) + " " + std::to_string(mesh.F(f, 1)) + " " + std::to_string(mesh.F(f, 2));
    for (int k = 0; k < 3; ++k) s += " " + std::to_string(std::clamp(colors(f, k), 0, 255));
    s += "\n";
  }
  write_file_atomic(path, s);
}

}  // namespace uvbrush::io
