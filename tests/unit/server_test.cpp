// API tests against a running `uvbrush serve` (the real HTTP server on a loopback port, in this
// process), plus the hardening rules: limits, malformed bodies, path traversal, sessions per tab,
// cancel, time limits, clients that disconnect mid-request, and a bounded load test.
#include <cmath>
#include <cstdio>
#include <sstream>
#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <future>
#include <map>
#include <set>
#include <thread>

#include <gmock/gmock.h>
#include <nlohmann/json.hpp>

#include "test_meshes.h"
#include "uvbrush/io/mesh_io.h"
#include "uvbrush/mesh/generate.h"
#include "uvbrush/pipeline.h"
#include "uvbrush/server/http.h"

// Last: <httplib.h> pulls in <resolv.h>, whose `_res` macro breaks Eigen's headers.
#include <httplib.h>

namespace {

using json = nlohmann::json;
using namespace std::chrono_literals;

const httplib::Headers kNone;
const char* kBin = "application/octet-stream";
const char* kJson = "application/json";

class RunningServer {
 public:
  explicit RunningServer(uvbrush::server::ApiOptions api = {}, int read_timeout_s = 2,
                         std::function<void(uvbrush::server::HttpOptions&)> tune = {}) {
    uvbrush::server::HttpOptions h;
    h.port = 0;
    h.threads = 16;
    h.read_timeout_s = read_timeout_s;
    if (tune) tune(h);
    std::promise<int> bound;
    auto f = bound.get_future();
    thread_ = std::thread([this, h, api, p = std::move(bound)]() mutable {
      try {
        uvbrush::server::serve(h, api, [&](int port) { p.set_value(port); }, [this] { return stop_.load(); });
      } catch (...) {
        p.set_exception(std::current_exception());
      }
    });
    port_ = f.get();
  }
  ~RunningServer() {
    stop_ = true;
    thread_.join();
  }
  int port() const { return port_; }
  // A client that presents the API token, read from GET / as a script would.
  httplib::Client client() const {
    httplib::Client c("127.0.0.1", port_);
    c.set_read_timeout(120, 0);
    c.set_default_headers({{"X-Uvbrush-Token", token()}});
    return c;
  }
  httplib::Client client_without_token() const {
    httplib::Client c("127.0.0.1", port_);
    c.set_read_timeout(120, 0);
    return c;
  }
  std::string token() const {
    httplib::Client c("127.0.0.1", port_);
    const auto r = c.Get("/");
    return r ? r->get_header_value("X-Uvbrush-Token") : "";
  }

 private:
  std::atomic<bool> stop_{false};
  std::thread thread_;
  int port_ = 0;
};

json body_json(const httplib::Result& r) {
  EXPECT_TRUE(r) << "no response";
  if (!r) return {};
  return json::parse(r->body, nullptr, false);
}

// A raw TCP connection to the server on loopback with `bytes` sent; -1 when either step failed.
int send_raw(int port, const std::string& bytes) {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(static_cast<std::uint16_t>(port));
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0 ||
      ::send(fd, bytes.data(), bytes.size(), MSG_NOSIGNAL) != static_cast<ssize_t>(bytes.size())) {
    ::close(fd);
    return -1;
  }
  return fd;
}

std::string new_session(httplib::Client& c) {
  const auto r = c.Post("/api/session", "", kJson);
  EXPECT_TRUE(r && r->status == 200);
  return body_json(r)["session"].get<std::string>();
}

json wait_job(httplib::Client& c, const std::string& s, double timeout_s = 120) {
  const auto t0 = std::chrono::steady_clock::now();
  for (;;) {
    const json j = body_json(c.Get(("/api/job?session=" + s).c_str()));
    if (j["state"] != "running") return j;
    if (std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() > timeout_s) return j;
    std::this_thread::sleep_for(20ms);
  }
}

void expect_error(const httplib::Result& r, int status, const std::string& needle) {
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, status) << r->body;
  const json j = json::parse(r->body, nullptr, false);
  ASSERT_TRUE(j.is_object()) << r->body;
  ASSERT_TRUE(j.contains("error")) << r->body;
  EXPECT_NE(j["error"].get<std::string>().find(needle), std::string::npos) << j["error"];
}

// The arrays of a binary frame ("UVBF", u32 header length, JSON header, 4-byte arrays), by name.
std::map<std::string, std::vector<std::uint32_t>> frame_arrays(const std::string& body, json* header = nullptr) {
  std::uint32_t head = 0;
  std::memcpy(&head, body.data() + 4, 4);
  const json h = json::parse(body.substr(8, head));
  if (header) *header = h;
  std::map<std::string, std::vector<std::uint32_t>> out;
  std::size_t offset = 8 + head;
  for (const auto& a : h["arrays"]) {
    std::vector<std::uint32_t> v(a["count"].get<std::size_t>());
    std::memcpy(v.data(), body.data() + offset, 4 * v.size());
    offset += 4 * v.size();
    out[a["name"].get<std::string>()] = std::move(v);
  }
  return out;
}
float as_float(std::uint32_t bits) {
  float f = 0;
  std::memcpy(&f, &bits, 4);
  return f;
}

std::string cube_obj(int n) { return uvbrush::io::obj_text(uvbrush::generate_cube(n), nullptr); }

}  // namespace

// Issue 20 over the wire: an assist job with a target ratio and named groups in the selection
// reports each group's ratio; a bad group is a 400 naming the problem.
TEST(Server, AssistJobTakesRatioTargetsAndNamedGroups) {
  RunningServer srv;
  auto c = srv.client();
  const std::string s = new_session(c);
  const std::string q = "?session=" + s;
  ASSERT_EQ(c.Post(("/api/load" + q + "&name=cube.obj").c_str(), cube_obj(12), kBin)->status, 200);
  ASSERT_EQ(c.Post(("/api/jobs/param" + q).c_str(), "{}", kJson)->status, 202);
  ASSERT_EQ(wait_job(c, s)["state"], "done");
  const json sharp = body_json(c.Post(("/api/sharp" + q).c_str(), R"({"angle": 30})", kJson));
  std::vector<int> half_a, half_b;
  for (size_t i = 0; i < sharp["adjust"].size(); ++i) (i % 2 ? half_b : half_a).push_back(sharp["adjust"][i].get<int>());
  const json sel = {{"groups", {{{"name", "a"}, {"faces", half_a}, {"adjust_ratio", 2.0}}, {{"name", "b"}, {"faces", half_b}}}}};
  auto r = c.Post(("/api/jobs/assist" + q).c_str(), json{{"selection", sel}}.dump(), kJson);
  ASSERT_EQ(r->status, 202) << r->body;
  json job = wait_job(c, s);
  ASSERT_EQ(job["state"], "done") << job.dump();
  const json& groups = job["result"]["adjust_ratio"]["groups"];
  ASSERT_EQ(groups.size(), 2u) << job.dump();
  EXPECT_EQ(groups[0]["name"], "a");
  EXPECT_NEAR(groups[0]["achieved"].get<double>() / 2.0, 1.0, 0.05);
  EXPECT_EQ(groups[1]["requested"], 0.0);
  EXPECT_EQ(job["result"]["flipped"], 0);
  r = c.Post(("/api/jobs/assist" + q).c_str(), json{{"selection", sharp}, {"adjust_ratio", 2.5}}.dump(), kJson);
  ASSERT_EQ(r->status, 202) << r->body;
  job = wait_job(c, s);
  ASSERT_EQ(job["state"], "done") << job.dump();
  EXPECT_NEAR(job["result"]["adjust_ratio"]["achieved"].get<double>() / 2.5, 1.0, 0.05) << job.dump();
  const json bad = {{"groups", {{{"name", "a"}, {"faces", half_a}}, {{"name", "a"}, {"faces", half_b}}}}};
  expect_error(c.Post(("/api/jobs/assist" + q).c_str(), json{{"selection", bad}}.dump(), kJson), 400, "two groups are named");
}

// Issue 18: a mesh's own UVs as the initial map (the CLI's --init) when they are one chart on the
// square; otherwise the job fails with the core's reason, and a mesh without UVs is refused.
TEST(Server, StartsFromTheFilesOwnUvsWhenTheyAreOneSquareChart) {
  RunningServer srv;
  auto c = srv.client();
  const std::string s = new_session(c);
  const std::string q = "?session=" + s;
  ASSERT_EQ(c.Post(("/api/load" + q + "&name=cube.obj").c_str(), cube_obj(6), kBin)->status, 200);
  ASSERT_EQ(body_json(c.Get(("/api/state" + q).c_str()))["model"]["has_uv"], false);
  expect_error(c.Post(("/api/jobs/param" + q).c_str(), R"({"init": "file"})", kJson), 409, "no UVs of its own");
  const uvbrush::TriMesh cube = uvbrush::generate_cube(6);
  const uvbrush::ParamResult p = uvbrush::parameterize(cube);
  ASSERT_EQ(c.Post(("/api/load" + q + "&name=cube_uv.obj").c_str(), uvbrush::io::obj_text(p.mesh, &p.uv), kBin)->status, 200);
  ASSERT_EQ(body_json(c.Get(("/api/state" + q).c_str()))["model"]["has_uv"], true);
  expect_error(c.Post(("/api/jobs/param" + q).c_str(), R"({"init": "mine"})", kJson), 400, "init");
  expect_error(c.Post(("/api/jobs/param" + q).c_str(), R"({"init": "file", "grid": 65})", kJson), 400, "no other settings");
  ASSERT_EQ(c.Post(("/api/jobs/param" + q).c_str(), R"({"init": "file"})", kJson)->status, 202);
  json job = wait_job(c, s);
  ASSERT_EQ(job["state"], "done") << job.dump();
  EXPECT_EQ(job["result"]["from_file"], true);
  EXPECT_NEAR(job["result"]["L2_stretch"].get<double>(), p.metrics.l2_stretch, 1e-9);
  // The same UVs squeezed into half the square: not a square chart, the job says why.
  uvbrush::UvMap half = p.uv;
  half.uv *= 0.5;
  ASSERT_EQ(c.Post(("/api/load" + q + "&name=half.obj").c_str(), uvbrush::io::obj_text(p.mesh, &half), kBin)->status, 200);
  ASSERT_EQ(c.Post(("/api/jobs/param" + q).c_str(), R"({"init": "file"})", kJson)->status, 202);
  job = wait_job(c, s);
  EXPECT_EQ(job["state"], "failed") << job.dump();
  EXPECT_NE(job["error"].get<std::string>().find("cannot be the initial map"), std::string::npos) << job.dump();
}

TEST(Server, FullFlowOnAGeneratedCube) {
  RunningServer srv;
  auto c = srv.client();
  const std::string s = new_session(c);
  const std::string q = "?session=" + s;
  auto r = c.Post(("/api/load" + q + "&name=cube.obj").c_str(), cube_obj(8), kBin);
  ASSERT_EQ(r->status, 200) << r->body;
  EXPECT_EQ(body_json(r)["model"]["faces"], 768);
  r = c.Post(("/api/jobs/param" + q).c_str(), R"({"grid": 65})", kJson);
  ASSERT_EQ(r->status, 202) << r->body;
  json job = wait_job(c, s);
  ASSERT_EQ(job["state"], "done") << job.dump();
  EXPECT_EQ(job["result"]["flipped"], 0);
  EXPECT_LT(job["result"]["L2_stretch"].get<double>(), 1.4);

  // Geometry frame: magic, header, arrays of the announced sizes.
  r = c.Get(("/api/geometry" + q).c_str());
  ASSERT_EQ(r->status, 200);
  ASSERT_EQ(r->body.substr(0, 4), "UVBF");
  std::uint32_t head = 0;
  std::memcpy(&head, r->body.data() + 4, 4);
  const json h = json::parse(r->body.substr(8, head));
  std::size_t bytes = 0;
  for (const auto& a : h["arrays"]) bytes += 4 * a["count"].get<std::size_t>();
  EXPECT_EQ(r->body.size(), 8 + head + bytes);
  EXPECT_EQ(h["faces"], 768);

  // Paint the sharp edges, preview (spring), then the descent, then a remesh.
  const json sharp = body_json(c.Post(("/api/sharp" + q).c_str(), R"({"angle": 30})", kJson));
  ASSERT_GT(sharp["adjust"].size(), 100u);
  r = c.Post(("/api/preview" + q).c_str(), json{{"selection", sharp}}.dump(), kJson);
  ASSERT_EQ(r->status, 200) << r->body;
  std::memcpy(&head, r->body.data() + 4, 4);
  const json pm = json::parse(r->body.substr(8, head))["metrics"];
  EXPECT_GT(pm["adjust"]["density_after"].get<double>(), 1.5);
  EXPECT_EQ(pm["flipped"], 0);
  r = c.Post(("/api/jobs/assist" + q).c_str(), json{{"selection", sharp}, {"sweeps", 5}}.dump(), kJson);
  ASSERT_EQ(r->status, 202) << r->body;
  job = wait_job(c, s);
  ASSERT_EQ(job["state"], "done") << job.dump();
  EXPECT_GT(job["result"]["adjust"]["density_after"].get<double>(), job["result"]["adjust"]["density_before"].get<double>());
  EXPECT_EQ(job["result"]["flipped"], 0);
  // Result slots: the descent does not replace the preview; "assisted" names the last one.
  json st = body_json(c.Get(("/api/state" + q).c_str()));
  EXPECT_EQ(st["assisted_slot"], "descent");
  for (const char* k : {"initial", "descent", "preview"}) EXPECT_TRUE(st["slots"].contains(k)) << k << " " << st["slots"].dump();
  EXPECT_FALSE(st["slots"].contains("spring"));
  EXPECT_EQ(st["slots"]["preview"]["preview"], true);
  EXPECT_EQ(st["slots"]["descent"]["solver"], "descent");
  // The initial map's frame carries its seams: both mates of each cut edge, a path id per edge.
  r = c.Get(("/api/uv" + q).c_str());
  ASSERT_EQ(r->status, 200);
  std::memcpy(&head, r->body.data() + 4, 4);
  std::map<std::string, std::vector<std::uint32_t>> initial_arrays = frame_arrays(r->body);
  {
    // A closed cube: every seam edge has its mate, on a cut-path, and the mates' UVs differ (that
    // is what makes it a seam).
    const auto& sides = initial_arrays["seam_sides"];
    const auto& path = initial_arrays["seam_path"];
    const auto& uv = initial_arrays["uv"];
    ASSERT_GT(path.size(), 0u);
    ASSERT_EQ(sides.size(), 4 * path.size());
    for (std::size_t e = 0; e < path.size(); ++e) {
      const int f = static_cast<int>(sides[4 * e]), k = static_cast<int>(sides[4 * e + 1]);
      const int g = static_cast<int>(sides[4 * e + 2]), j = static_cast<int>(sides[4 * e + 3]);
      ASSERT_GE(g, 0) << "edge " << e << " has no mate on a closed mesh";
      EXPECT_GE(static_cast<int>(path[e]), 0);
      // The mate runs the edge backwards: (f, k) meets (g, j + 1) at one end.
      const auto at = [&](int face, int corner, int d) { return as_float(uv[6 * face + 2 * ((corner % 3 + 3) % 3) + d]); };
      const double gap = std::hypot(at(f, k, 0) - at(g, j + 1, 0), at(f, k, 1) - at(g, j + 1, 1)) +
                         std::hypot(at(f, k + 1, 0) - at(g, j, 0), at(f, k + 1, 1) - at(g, j, 1));
      EXPECT_GT(gap, 1e-6) << "seam edge " << e << " has the same UVs on both sides";
    }
    EXPECT_EQ(initial_arrays["density"].size(), 768u);
    EXPECT_EQ(initial_arrays["uv_faces"].size(), 3u * 768u);
  }

  r = c.Get(("/api/uv" + q + "&which=preview").c_str());
  ASSERT_EQ(r->status, 200) << r->body;
  std::memcpy(&head, r->body.data() + 4, 4);
  EXPECT_EQ(json::parse(r->body.substr(8, head))["metrics"]["preview"], true);
  expect_error(c.Get(("/api/uv" + q + "&which=spring").c_str()), 409, "spring solver");
  expect_error(c.Get(("/api/remesh" + q + "&which=descent").c_str()), 409, "remesh first");
  r = c.Post(("/api/jobs/remesh" + q).c_str(), R"({"which": "assisted", "grid": 65})", kJson);
  ASSERT_EQ(r->status, 202) << r->body;
  job = wait_job(c, s);
  ASSERT_EQ(job["state"], "done") << job.dump();
  EXPECT_EQ(job["result"]["genus"], 0);
  EXPECT_EQ(job["result"]["boundary_loops"], 0);
  EXPECT_TRUE(job["result"]["manifold"].get<bool>());
  st = body_json(c.Get(("/api/state" + q).c_str()));
  EXPECT_TRUE(st["remesh"].contains("descent")) << st["remesh"].dump();
  EXPECT_TRUE(st["remesh"].contains("assisted"));
  EXPECT_FALSE(st["remesh"].contains("preview"));
  // The server says which sizes the map supports; one that does not fit the boundary quantum is
  // re-quantised, one below the cut's minimum is refused with the reason.
  const json grids = body_json(c.Get(("/api/grids" + q + "&n=64").c_str()));
  ASSERT_TRUE(grids.contains("quantum")) << grids.dump();
  EXPECT_EQ(64 % grids["quantum"].get<int>(), 0);
  EXPECT_EQ(grids["fit"], "requantize");
  EXPECT_FALSE(grids["suggested"].empty());
  r = c.Post(("/api/jobs/remesh" + q).c_str(), R"({"grid": 64})", kJson);
  ASSERT_EQ(r->status, 202) << r->body;
  job = wait_job(c, s);
  ASSERT_EQ(job["state"], "done") << job.dump();
  EXPECT_TRUE(job["result"]["requantized"].get<bool>());
  EXPECT_GT(job["result"]["max_uv_displacement"].get<double>(), 0);
  EXPECT_EQ(job["result"]["genus"], 0);
  EXPECT_EQ(job["result"]["boundary_loops"], 0);
  const int coarse = grids["min_grid"].get<int>() - 1;
  if (coarse >= 2) {
    expect_error(c.Post(("/api/jobs/remesh" + q).c_str(), json{{"grid", coarse}}.dump(), kJson), 400, "too coarse");
  }
  // Errors carry their type as well as the message.
  r = c.Post(("/api/jobs/remesh" + q).c_str(), R"({"grid": 1})", kJson);
  EXPECT_EQ(r->status, 400);
  EXPECT_EQ(body_json(r)["type"], "usage");

  // Exports parse with the library's own readers.
  r = c.Get(("/api/export" + q + "&what=obj&which=assisted").c_str());
  ASSERT_EQ(r->status, 200);
  EXPECT_NE(r->get_header_value("Content-Disposition").find("cube_assisted.obj"), std::string::npos);
  const uvbrush::io::LoadedMesh exported = uvbrush::io::parse_obj(r->body, "export");
  ASSERT_TRUE(exported.uv.has_value());
  EXPECT_EQ(exported.mesh.n_faces(), 768);
  r = c.Get(("/api/export" + q + "&what=gi_png&which=assisted").c_str());
  ASSERT_EQ(r->status, 200);
  EXPECT_EQ(r->body.substr(1, 3), "PNG");
  r = c.Get(("/api/export" + q + "&what=remesh&which=assisted").c_str());
  EXPECT_EQ(uvbrush::io::parse_obj(r->body, "remesh").mesh.n_faces(), 2 * 64 * 64);
  r = c.Get(("/api/export" + q + "&what=selection").c_str());
  EXPECT_EQ(json::parse(r->body)["adjust"].size(), sharp["adjust"].size());
  expect_error(c.Get(("/api/export" + q + "&what=passwd").c_str()), 400, "what");
  // A compact preview: wedge UVs that the initial map's UV faces expand to the full preview.
  r = c.Post(("/api/preview" + q).c_str(), json{{"selection", sharp}, {"compact", true}, {"colours", false}}.dump(), kJson);
  ASSERT_EQ(r->status, 200) << r->body;
  {
    auto compact = frame_arrays(r->body);
    EXPECT_EQ(compact.count("stretch"), 0u);
    EXPECT_EQ(compact.count("uv"), 0u);
    const auto& w = compact["wedge_uv"];
    auto full = frame_arrays(c.Get(("/api/uv" + q + "&which=preview").c_str())->body);
    const auto& F = initial_arrays["uv_faces"];
    ASSERT_EQ(full["uv"].size(), 2 * F.size());
    for (std::size_t corner = 0; corner < F.size(); ++corner)
      for (int d = 0; d < 2; ++d) ASSERT_EQ(w.at(2 * F[corner] + d), full["uv"][2 * corner + d]) << corner;
  }
  expect_error(c.Post(("/api/preview" + q).c_str(), R"({"compact": 1})", kJson), 400, "compact");
  expect_error(c.Get(("/api/uv" + q + "&which=assisted2").c_str()), 400, "which");
}

TEST(Server, TwoPartsMapAsAnAtlasAndRemeshPartByPart) {
  RunningServer srv;
  auto c = srv.client();
  const std::string s = new_session(c);
  const std::string q = "?session=" + s;
  // two cubes side by side in one OBJ
  const uvbrush::TriMesh cube = uvbrush::generate_cube(4);
  uvbrush::TriMesh both;
  both.V.resize(2 * cube.n_vertices(), 3);
  both.V << cube.V, cube.V.rowwise() + Eigen::RowVector3d(5, 0, 0);
  both.F.resize(2 * cube.n_faces(), 3);
  both.F << cube.F, cube.F.array() + cube.n_vertices();
  const std::string two = uvbrush::io::obj_text(both, nullptr);
  auto r = c.Post(("/api/load" + q + "&name=two.obj").c_str(), two, kBin);
  ASSERT_EQ(r->status, 200) << r->body;
  EXPECT_EQ(body_json(r)["model"]["components"], 2);
  r = c.Post(("/api/jobs/param" + q).c_str(), R"({"grid": 33})", kJson);
  ASSERT_EQ(r->status, 202) << r->body;
  json job = wait_job(c, s);
  ASSERT_EQ(job["state"], "done") << job.dump();
  EXPECT_EQ(job["result"]["parts"], 2);
  EXPECT_EQ(job["result"]["flipped"], 0);
  EXPECT_FALSE(job["result"]["grids"].empty());
  r = c.Post(("/api/jobs/remesh" + q).c_str(), R"({"grid": 33})", kJson);
  ASSERT_EQ(r->status, 202) << r->body;
  job = wait_job(c, s);
  ASSERT_EQ(job["state"], "done") << job.dump();
  EXPECT_EQ(job["result"]["components"], 2);
  EXPECT_TRUE(job["result"]["manifold"].get<bool>());
  // assist needs one part: a clear refusal, not a crash
  r = c.Post(("/api/jobs/assist" + q).c_str(), json{{"selection", {{"adjust", {0, 1, 2}}}}}.dump(), kJson);
  if (r->status == 202) {
    job = wait_job(c, s);
    EXPECT_EQ(job["state"], "failed") << job.dump();
    EXPECT_THAT(job.dump(), ::testing::HasSubstr("2 parts"));
  } else {
    EXPECT_THAT(r->body, ::testing::HasSubstr("2 parts"));
  }
}

TEST(Server, RejectsMalformedRequestsWithJsonErrors) {
  uvbrush::server::ApiOptions o;
  o.max_upload_bytes = 200'000;
  o.max_faces = 5000;
  RunningServer srv(o);
  auto c = srv.client();
  const std::string s = new_session(c);
  const std::string q = "?session=" + s;
  expect_error(c.Get("/api/nope"), 404, "no such route");
  expect_error(c.Get("/api/state"), 400, "missing ?session=");
  expect_error(c.Get("/api/state?session=0123"), 404, "unknown session");
  expect_error(c.Get(("/api/load" + q).c_str()), 405, "not allowed");
  expect_error(c.Post(("/api/jobs/param" + q).c_str(), "{}", kJson), 409, "no mesh loaded");
  expect_error(c.Post(("/api/generate" + q).c_str(), "{not json", kJson), 400, "malformed JSON");
  {
    // A selection nested 100,000 levels deep (200 KB) is refused, not recursed into (issue 19).
    std::string deep = std::string(100000, '[') + std::string(100000, ']');
    const auto g = c.Post(("/api/generate" + q).c_str(), R"({"n": 2})", kJson);
    ASSERT_EQ(g->status, 200) << g->body;
    expect_error(c.Post(("/api/selection" + q).c_str(), "{\"adjust\": " + deep + "}", kJson), 400, "deeper than 64");
  }
  expect_error(c.Post(("/api/generate" + q).c_str(), "[1,2]", kJson), 400, "must be an object");
  expect_error(c.Post(("/api/generate" + q).c_str(), R"({"shape":"cube","n":"7"})", kJson), 400, "n: must be a number");
  expect_error(c.Post(("/api/generate" + q).c_str(), R"({"shape":"klein"})", kJson), 400, "not one of");
  expect_error(c.Post(("/api/generate" + q).c_str(), R"({"n": 1e9})", kJson), 400, "outside");
  expect_error(c.Post(("/api/generate" + q).c_str(), R"({"n": 2.5})", kJson), 400, "integer");
  expect_error(c.Post(("/api/generate" + q).c_str(), R"({"shape":"cube","rm":"-rf"})", kJson), 400, "unknown key 'rm'");
  expect_error(c.Post(("/api/generate" + q).c_str(), R"({"n": 40})", kJson), 413, "at most 5000");
  // Uploads: format from the name only, no paths, the size limit, broken content.
  expect_error(c.Post(("/api/load" + q + "&name=cube.exe").c_str(), "MZ", kBin), 422, "unknown mesh format");
  expect_error(c.Post(("/api/load" + q).c_str(), cube_obj(2), kBin), 400, "name");
  expect_error(c.Post(("/api/load" + q + "&name=x.obj").c_str(), "", kBin), 422, "empty");
  expect_error(c.Post(("/api/load" + q + "&name=x.obj").c_str(), std::string(300'000, 'v'), kBin), 413, "too large");
  expect_error(c.Post(("/api/load" + q + "&name=x.obj").c_str(), "v 0 0 0\nv 1 0 0\nf 1 2 3\n", kBin), 422, "x.obj");
  {  // what no repair fixes: a Moebius strip (a non-manifold edge would be split and load)
    std::string moebius;
    for (int i = 0; i < 5; ++i) {
      const double a = 2 * 3.14159265358979 * i / 5, w = 0.3 * std::cos(a / 2), h = 0.3 * std::sin(a / 2);
      moebius += "v " + std::to_string((1 + w) * std::cos(a)) + " " + std::to_string((1 + w) * std::sin(a)) + " " + std::to_string(h) + "\n";
      moebius += "v " + std::to_string((1 - w) * std::cos(a)) + " " + std::to_string((1 - w) * std::sin(a)) + " " + std::to_string(-h) + "\n";
    }
    for (int i = 0; i < 5; ++i) {
      int a = 2 * i + 1, b = 2 * i + 2, cc = 2 * ((i + 1) % 5) + 1, d = 2 * ((i + 1) % 5) + 2;
      if (i == 4) std::swap(cc, d);
      moebius += "f " + std::to_string(a) + " " + std::to_string(b) + " " + std::to_string(d) + "\nf " + std::to_string(a) + " " +
                 std::to_string(d) + " " + std::to_string(cc) + "\n";
    }
    expect_error(c.Post(("/api/load" + q + "&name=x.obj").c_str(), moebius, kBin), 422, "not orientable");
  }
  auto r = c.Post(("/api/load" + q + "&name=../../etc/cube.obj").c_str(), cube_obj(4), kBin);
  ASSERT_EQ(r->status, 200) << r->body;
  EXPECT_EQ(body_json(r)["model"]["name"], "cube.obj");  // a name, never a path
  // Selections: ids in range, known keys only.
  expect_error(c.Post(("/api/selection" + q).c_str(), R"({"adjust":[0, 99999]})", kJson), 400, "out of range");
  expect_error(c.Post(("/api/selection" + q).c_str(), R"({"adjust":[-1]})", kJson), 400, "selection");
  expect_error(c.Post(("/api/selection" + q).c_str(), R"({"adjust":[1.5]})", kJson), 400, "selection");
  expect_error(c.Post(("/api/selection" + q).c_str(), R"({"paint":[1]})", kJson), 400, "paint");
  expect_error(c.Post(("/api/jobs/assist" + q).c_str(), "{}", kJson), 409, "initial map first");
  expect_error(c.Post(("/api/preview" + q).c_str(), "{}", kJson), 409, "initial map first");
  expect_error(c.Get(("/api/uv" + q + "&which=both").c_str()), 400, "which");
  // Not UTF-8 in a parameter echoed by the message (fuzz_server): still a JSON answer.
  expect_error(c.Get(("/api/export" + q + "&what=%FF%FEobj").c_str()), 400, "what");
  ASSERT_EQ(c.Post(("/api/load" + q + "&name=%FF%FE.obj").c_str(), cube_obj(2), kBin)->status, 200);
  EXPECT_TRUE(body_json(c.Get(("/api/state" + q).c_str())).is_object());
  // Form-encoded bodies are capped by cpp-httplib; the message says what to do instead.
  expect_error(c.Post(("/api/load" + q + "&name=x.obj").c_str(), std::string(20000, 'a'), "application/x-www-form-urlencoded"), 413,
               "application/octet-stream");
}

TEST(Server, NoPathReachesTheFileSystem) {
  RunningServer srv;
  auto c = srv.client();
  for (const char* p : {"/../../../../etc/passwd", "/%2e%2e/%2e%2e/%2e%2e/etc/passwd", "/assets/../../../etc/passwd",
                        "/..%2f..%2f..%2fetc%2fpasswd", "/etc/passwd", "//etc/passwd", "/api/../../etc/passwd"}) {
    const auto r = c.Get(p);
    if (!r) continue;  // httplib may refuse the request line outright
    EXPECT_GE(r->status, 400) << p;
    EXPECT_EQ(r->body.find("root:"), std::string::npos) << p;
  }
  const auto r = c.Get("/");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200);  // the front end (or the notice that it is not built)
}

TEST(Server, EachTabKeepsItsOwnState) {
  RunningServer srv;
  auto c = srv.client();
  const std::string a = new_session(c), b = new_session(c);
  ASSERT_NE(a, b);
  ASSERT_EQ(c.Post(("/api/generate?session=" + a).c_str(), R"({"shape":"torus","n":12})", kJson)->status, 200);
  ASSERT_EQ(c.Post(("/api/generate?session=" + b).c_str(), R"({"shape":"cube","n":3})", kJson)->status, 200);
  EXPECT_EQ(body_json(c.Get(("/api/state?session=" + a).c_str()))["model"]["genus"], 1);
  EXPECT_EQ(body_json(c.Get(("/api/state?session=" + b).c_str()))["model"]["genus"], 0);
  ASSERT_EQ(c.Post(("/api/jobs/param?session=" + a).c_str(), "{}", kJson)->status, 202);
  EXPECT_EQ(wait_job(c, a)["state"], "done");
  EXPECT_TRUE(body_json(c.Get(("/api/state?session=" + b).c_str()))["initial"].is_null());
  ASSERT_EQ(c.Delete(("/api/session?session=" + a).c_str())->status, 200);
  expect_error(c.Get(("/api/state?session=" + a).c_str()), 404, "unknown session");
  EXPECT_EQ(body_json(c.Get(("/api/state?session=" + b).c_str()))["model"]["faces"], 108);
}

// A 320k-face torus: its map takes several seconds here, well past the 0.3 s and 0.2 s of this
// test even on a machine several times faster (the 51k-face torus of before maps in about 0.2 s).
TEST(Server, LongJobsCanBeCancelledAndAreTimeLimited) {
  uvbrush::server::ApiOptions o;
  o.max_jobs = 1;
  o.job_time_limit_s = 30;
  RunningServer srv(o);
  auto c = srv.client();
  const std::string s = new_session(c), t = new_session(c);
  ASSERT_EQ(c.Post(("/api/generate?session=" + s).c_str(), R"({"shape":"torus","n":400})", kJson)->status, 200);
  ASSERT_EQ(c.Post(("/api/generate?session=" + t).c_str(), R"({"shape":"cube","n":4})", kJson)->status, 200);
  ASSERT_EQ(c.Post(("/api/jobs/param?session=" + s).c_str(), "{}", kJson)->status, 202);
  // One job at a time here: a second one elsewhere is told to wait; a second in the tab, too.
  expect_error(c.Post(("/api/jobs/param?session=" + t).c_str(), "{}", kJson), 429, "busy");
  expect_error(c.Post(("/api/jobs/param?session=" + s).c_str(), "{}", kJson), 409, "running");
  std::this_thread::sleep_for(300ms);
  const auto t0 = std::chrono::steady_clock::now();
  ASSERT_EQ(c.Post(("/api/job/cancel?session=" + s).c_str(), "{}", kJson)->status, 200);
  const json j = wait_job(c, s, 60);
  EXPECT_EQ(j["state"], "cancelled") << j.dump();
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 20.0);
  // A new job starts right after.
  ASSERT_EQ(c.Post(("/api/jobs/param?session=" + t).c_str(), "{}", kJson)->status, 202);
  EXPECT_EQ(wait_job(c, t)["state"], "done");

  uvbrush::server::ApiOptions limited;
  limited.job_time_limit_s = 0.2;
  RunningServer srv2(limited);
  auto c2 = srv2.client();
  const std::string u = new_session(c2);
  ASSERT_EQ(c2.Post(("/api/generate?session=" + u).c_str(), R"({"shape":"torus","n":400})", kJson)->status, 200);
  ASSERT_EQ(c2.Post(("/api/jobs/param?session=" + u).c_str(), "{}", kJson)->status, 202);
  const json k = wait_job(c2, u, 60);
  EXPECT_EQ(k["state"], "cancelled");
  EXPECT_NE(k.value("error", "").find("time limit"), std::string::npos) << k.dump();
}

TEST(Server, SurvivesClientsThatDisconnectMidRequest) {
  RunningServer srv({}, 1);
  auto c = srv.client();
  const std::string s = new_session(c);
  auto raw = [&](const std::string& bytes, bool wait_reply) {
    const int fd = send_raw(srv.port(), bytes);
    ASSERT_GE(fd, 0);
    if (wait_reply) {
      char buf[256];
      (void)::recv(fd, buf, sizeof buf, 0);
    }
    ::close(fd);
  };
  // Headers promising 10 MB, 100 bytes sent, then gone.
  raw("POST /api/load?session=" + s + "&name=a.obj HTTP/1.1\r\nHost: x\r\nContent-Type: application/octet-stream\r\nContent-Length: 10000000\r\n\r\n" +
          std::string(100, 'v'), false);
  // Half a request line; a garbage request; a request whose reply is never read.
  raw("GET /api/sta", false);
  raw("\x16\x03\x01 not http at all\r\n\r\n", true);
  raw("GET /api/geometry?session=" + s + " HTTP/1.1\r\nHost: x\r\n\r\n", false);
  // A big download dropped after the first bytes.
  ASSERT_EQ(c.Post(("/api/generate?session=" + s).c_str(), R"({"shape":"sphere","n":60})", kJson)->status, 200);
  raw("GET /api/geometry?session=" + s + " HTTP/1.1\r\nHost: x\r\n\r\n", true);
  std::this_thread::sleep_for(1500ms);  // past the read timeout
  const auto h = c.Get("/api/health");
  ASSERT_TRUE(h);
  EXPECT_EQ(h->status, 200);
  EXPECT_EQ(body_json(c.Get(("/api/state?session=" + s).c_str()))["model"]["faces"], 8 * 60 * 60);
}

TEST(Server, RefusesCompressedChunkedAndOversizedBodiesBeforeReadingThem) {
  RunningServer srv({}, 1);
  // Only the headers and one chunk are sent: the reply must come without the rest of the body.
  auto reply_to = [&](const std::string& head) {
    const int fd = send_raw(srv.port(), head);
    if (fd < 0) return std::string("(connect or send failed)");
    timeval tv{5, 0};
    ::setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
    char buf[512] = {0};
    const ssize_t n = ::recv(fd, buf, sizeof buf - 1, 0);
    ::close(fd);
    return n > 0 ? std::string(buf, static_cast<size_t>(n)) : std::string("(no reply)");
  };
  const std::string post = "POST /api/session HTTP/1.1\r\nHost: 127.0.0.1:" + std::to_string(srv.port()) +
                           "\r\nX-Uvbrush-Token: " + srv.token() + "\r\nContent-Type: application/json\r\n";
  EXPECT_THAT(reply_to(post + "Transfer-Encoding: chunked\r\n\r\n100000\r\n{"), testing::StartsWith("HTTP/1.1 411"));
  EXPECT_THAT(reply_to(post + "Content-Encoding: gzip\r\nContent-Length: 900000\r\n\r\n\x1f\x8b"), testing::StartsWith("HTTP/1.1 415"));
  EXPECT_THAT(reply_to(post + "Content-Length: 99999999999\r\n\r\n{"), testing::StartsWith("HTTP/1.1 413"));
  // A POST without a length (fuzz_http: it held a request thread until the read timeout).
  EXPECT_THAT(reply_to(post + "\r\n{}"), testing::StartsWith("HTTP/1.1 411"));
  auto c = srv.client();
  EXPECT_EQ(c.Post("/api/session", "{}", kJson)->status, 200);  // an ordinary request still works
}

TEST(Server, BoundedLoadTestHasNoServerErrors) {
  uvbrush::server::ApiOptions o;
  o.max_jobs = 4;
  RunningServer srv(o);
  const std::string cube = cube_obj(6);
  std::atomic<int> requests{0}, server_errors{0}, transport_errors{0}, busy{0};
  std::vector<std::thread> clients;
  for (int k = 0; k < 8; ++k)
    clients.emplace_back([&, k] {
      auto c = srv.client();
      auto count = [&](const httplib::Result& r) {
        ++requests;
        if (!r) return ++transport_errors, -1;
        if (r->status >= 500) ++server_errors;
        if (r->status == 429) ++busy;
        return r->status;
      };
      const auto sr = c.Post("/api/session", "", kJson);
      count(sr);
      if (!sr || sr->status != 200) return;
      const std::string s = json::parse(sr->body)["session"];
      for (int i = 0; i < 20; ++i) {
        switch ((i + k) % 5) {
          case 0: count(c.Post(("/api/load?session=" + s + "&name=c.obj").c_str(), cube, kBin)); break;
          case 1: count(c.Post(("/api/jobs/param?session=" + s).c_str(), "{}", kJson)); break;
          case 2: count(c.Get(("/api/job?session=" + s).c_str())); break;
          case 3: count(c.Post(("/api/preview?session=" + s).c_str(), R"({"selection":{"adjust":[1,2,3,4,5,6]}})", kJson)); break;
          default: count(c.Post(("/api/generate?session=" + s).c_str(), "{broken", kJson)); break;
        }
      }
      count(c.Delete(("/api/session?session=" + s).c_str()));
    });
  for (auto& t : clients) t.join();
  EXPECT_EQ(requests.load(), 8 * 22);
  EXPECT_EQ(server_errors.load(), 0);
  EXPECT_EQ(transport_errors.load(), 0);
  auto c = srv.client();
  const json h = body_json(c.Get("/api/health"));
  EXPECT_EQ(h["sessions"], 0);
}

namespace {

// Issue 19, items 2 and 3: a page of another site cannot drive the server on this machine.
TEST(Server, RefusesForeignPagesAndDnsRebinding) {
  RunningServer srv;
  auto c = srv.client();
  // DNS rebinding: a foreign Host never reaches the API (the mesh named on the command line).
  auto r = c.Get("/api/health", {{"Host", "attacker.example"}});
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 421) << r->body;
  r = c.Get("/api/health");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200) << r->body;
  // Cross-origin writes: a foreign Origin or Sec-Fetch-Site, and JSON sent as text/plain.
  r = c.Post("/api/session", {{"Origin", "http://evil.example"}}, "", kJson);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 403) << r->body;
  r = c.Post("/api/session", {{"Sec-Fetch-Site", "cross-site"}}, "", kJson);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 403) << r->body;
  EXPECT_EQ(body_json(c.Get("/api/health"))["sessions"], 0) << "the refused requests made no session";
  const std::string s = new_session(c);
  r = c.Post(("/api/generate?session=" + s).c_str(), R"({"n": 3})", "text/plain");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 415) << r->body;
  // The same-origin page works: its Origin is the server's own.
  r = c.Post(("/api/generate?session=" + s).c_str(), {{"Origin", "http://127.0.0.1:" + std::to_string(srv.port())}},
             R"({"n": 3})", kJson);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200) << r->body;
  // Session ids: 128 bits of hex, all distinct.
  std::set<std::string> ids;
  for (int i = 0; i < 32; ++i) {
    const std::string id = new_session(c);
    EXPECT_EQ(id.size(), 32u);
    EXPECT_EQ(id.find_first_not_of("0123456789abcdef"), std::string::npos) << id;
    ids.insert(id);
  }
  EXPECT_EQ(ids.size(), 32u);
}


TEST(Server, EveryApiCallNeedsThePagesToken) {
  // Issue 19 item 2: a per-server secret, handed to the page with index.html, on every API call.
  RunningServer srv;
  auto bare = srv.client_without_token();
  auto page = bare.Get("/");
  ASSERT_TRUE(page);
  const std::string token = page->get_header_value("X-Uvbrush-Token");
  EXPECT_EQ(token.size(), 64u);
  const std::string cookie = page->get_header_value("Set-Cookie");
  const std::string name = "uvbrush_token_" + std::to_string(srv.port());
  EXPECT_EQ(cookie.rfind(name + "=" + token + ";", 0), 0u) << cookie;
  EXPECT_NE(cookie.find("SameSite=Strict"), std::string::npos) << cookie;
  EXPECT_NE(cookie.find("HttpOnly"), std::string::npos) << cookie;
  EXPECT_EQ(srv.token().size(), 64u);
  EXPECT_EQ(srv.token(), token) << "one token per server";
  // Without it, or with a wrong one: 403 and nothing happens; /api/health stays open.
  auto r = bare.Post("/api/session", "", kJson);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 403) << r->body;
  EXPECT_NE(r->body.find("token"), std::string::npos) << r->body;
  std::string wrong = token;
  wrong[0] = wrong[0] == 'a' ? 'b' : 'a';
  r = bare.Post("/api/session", {{"X-Uvbrush-Token", wrong}}, "", kJson);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 403);
  r = bare.Get("/api/geometry?session=x");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 403);
  r = bare.Get("/api/health");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200);
  EXPECT_EQ(body_json(r)["sessions"], 0);
  // The browser's way: the cookie (among others), and the header for scripts.
  r = bare.Post("/api/session", {{"Cookie", "theme=dark; " + name + "=" + token}}, "", kJson);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200) << r->body;
  r = bare.Post("/api/session", {{"Cookie", "uvbrush_token_1=" + token}}, "", kJson);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 403) << "another port's cookie name";
  r = bare.Post("/api/session", {{"X-Uvbrush-Token", token}}, "", kJson);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200) << r->body;
  // A rebound name gets no page and so no token.
  r = bare.Get("/", {{"Host", "attacker.example"}});
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 421);
  EXPECT_FALSE(r->has_header("X-Uvbrush-Token"));
  EXPECT_FALSE(r->has_header("Set-Cookie"));
}


TEST(Server, UploadNamesMultipartAnd413SayWhatHappened) {
  // Issue 19 item 10: ?name= reached the download's file name, a multipart upload said "file is
  // empty", the 413 for a binary upload spoke of form-encoded bodies; --host was a string test.
  EXPECT_TRUE(uvbrush::server::is_loopback("127.0.0.1"));
  EXPECT_TRUE(uvbrush::server::is_loopback("127.255.0.9"));
  EXPECT_TRUE(uvbrush::server::is_loopback("::1"));
  EXPECT_TRUE(uvbrush::server::is_loopback("::ffff:127.0.0.1"));
  EXPECT_TRUE(uvbrush::server::is_loopback("localhost"));
  EXPECT_FALSE(uvbrush::server::is_loopback("127.evil.example"));
  EXPECT_FALSE(uvbrush::server::is_loopback("127.0.0.1.nip.io"));
  EXPECT_FALSE(uvbrush::server::is_loopback("0.0.0.0"));
  EXPECT_FALSE(uvbrush::server::is_loopback("::"));

  uvbrush::server::ApiOptions o;
  o.max_upload_bytes = 4096;
  RunningServer srv(o);
  auto c = srv.client();
  const std::string s = new_session(c);
  const std::string q = "?session=" + s;
  const std::string evil = "x.obj\"; filename*=UTF-8''evil.html; a=\".obj";
  auto r = c.Post(("/api/load" + q + "&name=" + httplib::detail::encode_query_param(evil)).c_str(), cube_obj(2), kBin);
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 200) << r->body;
  ASSERT_EQ(c.Post(("/api/jobs/param" + q).c_str(), "{}", kJson)->status, 202);
  ASSERT_EQ(wait_job(c, s)["state"], "done");
  r = c.Get(("/api/export" + q + "&what=obj").c_str());
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 200) << r->body;
  // Exactly our two parameters: a quoted ASCII name and the percent-encoded UTF-8 one (read raw:
  // httplib's client percent-decodes header values).
  std::string raw;
  {
    const int fd = send_raw(srv.port(), "GET /api/export" + q + "&what=obj HTTP/1.1\r\nHost: 127.0.0.1:" + std::to_string(srv.port()) +
                                            "\r\nX-Uvbrush-Token: " + srv.token() + "\r\n\r\n");
    char buf[4096];
    for (ssize_t n; raw.find("\r\n\r\n") == std::string::npos && (n = ::recv(fd, buf, sizeof buf, 0)) > 0;) raw.append(buf, static_cast<size_t>(n));
    ::close(fd);
  }
  const size_t at = raw.find("Content-Disposition: ");
  ASSERT_NE(at, std::string::npos) << raw;
  const std::string cd = raw.substr(at + 21, raw.find("\r\n", at) - at - 21);
  EXPECT_EQ(std::count(cd.begin(), cd.end(), '"'), 2) << cd;
  EXPECT_EQ(std::count(cd.begin(), cd.end(), ';'), 2) << cd;
  const size_t star = cd.find("filename*=UTF-8''");
  ASSERT_NE(star, std::string::npos) << cd;
  EXPECT_EQ(cd.find("filename*", star + 1), std::string::npos) << cd;
  EXPECT_EQ(cd.find_first_of("\"; '", star + 17), std::string::npos) << cd;
  // multipart: 415 with what to send instead, not "file is empty"
  httplib::MultipartFormDataItems items{{"file", cube_obj(2), "c.obj", "application/octet-stream"}};
  r = c.Post(("/api/load" + q + "&name=c.obj").c_str(), items);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 415) << r->body;
  EXPECT_NE(r->body.find("multipart"), std::string::npos) << r->body;
  // an oversized binary upload: the limit in bytes, no word of form encoding
  r = c.Post(("/api/load" + q + "&name=c.obj").c_str(), std::string(64 << 10, 'v'), kBin);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 413) << r->body;
  EXPECT_EQ(r->body.find("form"), std::string::npos) << r->body;
  EXPECT_NE(r->body.find("bytes"), std::string::npos) << r->body;
}


TEST(Server, MemoryBudgetRefusesBeforeTheMemoryIsSpent) {
  // Issue 19 item 4: a 64 MB selection took 2.1 GB, a 496 MB OBJ was parsed before the face
  // limit, a 2049 remesh of a small sphere asked 4.3 GB past --max-faces.
  uvbrush::server::ApiOptions o;
  o.memory_budget_bytes = std::size_t(115) << 20;
  o.max_faces = 100000;
  RunningServer srv(o);
  auto c = srv.client();
  const std::string a = new_session(c), b = new_session(c), cs = new_session(c);
  // A JSON body whose parse would take ~25x its size: refused from a counting pass, unparsed.
  std::string objects = R"({"selection": {"adjust": [0], "meta": [)";
  while (objects.size() < (std::size_t(24) << 20)) objects += "{},";
  objects += "{}]}}";
  const std::size_t peak0 = uvbrush::server::peak_resident_bytes();
  auto r = c.Post(("/api/selection?session=" + a).c_str(), objects, kJson);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 413) << r->body;
  EXPECT_NE(r->body.find("memory budget"), std::string::npos) << r->body;
  // The client's and the server's copies of the body stay (~4 x 24 MB); the parse (~25x) did not happen.
  EXPECT_LT(uvbrush::server::peak_resident_bytes() - peak0, std::size_t(300) << 20) << "the body was parsed";
  // The budget never held the parse: its peak is the body's own reservation, not ~25x it.
  EXPECT_LT(body_json(c.Get("/api/health"))["memory_budget"]["peak_bytes"].get<std::size_t>(), std::size_t(64) << 20);
  EXPECT_GT(uvbrush::server::json_peak_bytes(objects), 10 * objects.size()) << "the estimate sees the objects";
  // An upload announcing more faces than --max-faces: refused from its header or f lines.
  std::string big = "OFF\n3 200000 0\n0 0 0\n1 0 0\n0 1 0\n";
  r = c.Post(("/api/load?session=" + a + "&name=big.off").c_str(), big, kBin);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 413) << r->body;
  EXPECT_NE(r->body.find("200000 faces"), std::string::npos) << r->body;
  // Tabs hold their meshes' estimate (36 MB for a 22.5k-face torus). While a's map job holds its
  // 73 MB (the Newton polish's system included), b's torus must wait (429); with two tori
  // resident a third, larger one (32.4k faces, 52 MB) can never fit (413, not a 429 that would
  // never clear) until a tab goes.
  r = c.Post(("/api/generate?session=" + a).c_str(), R"({"shape": "torus", "n": 150})", kJson);
  ASSERT_EQ(r->status, 200) << r->body;
  ASSERT_EQ(c.Post(("/api/jobs/param?session=" + a).c_str(), "{}", kJson)->status, 202);
  r = c.Post(("/api/generate?session=" + b).c_str(), R"({"shape": "torus", "n": 150})", kJson);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 429) << r->body;
  EXPECT_NE(r->body.find("try again"), std::string::npos) << r->body;
  ASSERT_EQ(wait_job(c, a)["state"], "done");
  r = c.Post(("/api/generate?session=" + b).c_str(), R"({"shape": "torus", "n": 150})", kJson);
  ASSERT_EQ(r->status, 200) << r->body;
  r = c.Post(("/api/generate?session=" + cs).c_str(), R"({"shape": "torus", "n": 180})", kJson);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 413) << r->body;
  EXPECT_NE(r->body.find("close a tab"), std::string::npos) << r->body;
  const json h = body_json(c.Get("/api/health"));
  EXPECT_EQ(h["memory_budget"]["limit_bytes"], std::size_t(115) << 20);
  EXPECT_GE(h["memory_budget"]["in_use_bytes"].get<std::size_t>(), 2 * 22500 * uvbrush::server::kSessionBytesPerFace);
  ASSERT_EQ(c.Delete(("/api/session?session=" + a).c_str())->status, 200);
  r = c.Post(("/api/generate?session=" + cs).c_str(), R"({"shape": "torus", "n": 180})", kJson);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200) << r->body;
  // A remesh whose output passes --max-faces: 413 before any work.
  r = c.Post(("/api/generate?session=" + b).c_str(), R"({"shape": "sphere", "n": 4})", kJson);
  ASSERT_EQ(r->status, 200) << r->body;
  ASSERT_EQ(c.Post(("/api/jobs/param?session=" + b).c_str(), "{}", kJson)->status, 202);
  ASSERT_EQ(wait_job(c, b)["state"], "done");
  r = c.Post(("/api/jobs/remesh?session=" + b).c_str(), R"({"grid": 513})", kJson);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 413) << r->body;
  EXPECT_NE(r->body.find("faces, more than this server's limit"), std::string::npos) << r->body;
}


TEST(Server, SlowClientsCannotStarveOthers) {
  // Issue 19 item 5: 70 connections sending a header line every 5 s held all 64 request threads
  // for 40 s. Here 48 slow heads against 16 request threads, one line each every 0.25 s.
  RunningServer srv({}, 2, [](uvbrush::server::HttpOptions& h) { h.head_timeout_s = 1.5; });
  std::vector<int> slow;
  for (int i = 0; i < 48; ++i) {
    slow.push_back(send_raw(srv.port(), "GET /api/health HTTP/1.1\r\nHost: 127.0.0.1:" + std::to_string(srv.port()) + "\r\n"));
    ASSERT_GE(slow.back(), 0);
  }
  auto c = srv.client();
  const auto t0 = std::chrono::steady_clock::now();
  for (int k = 0; k < 5; ++k) {
    for (int fd : slow) ::send(fd, "X-Slow: 1\r\n", 11, MSG_NOSIGNAL);
    const auto t = std::chrono::steady_clock::now();
    const auto r = c.Get("/api/health");
    ASSERT_TRUE(r) << "a well-behaved client got no answer";
    EXPECT_EQ(r->status, 200);
    EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count(), 0.5) << "starved";
    std::this_thread::sleep_for(std::chrono::milliseconds(250));
  }
  // Past the head timeout every slow connection has its 408 and is closed.
  std::this_thread::sleep_until(t0 + std::chrono::milliseconds(2500));
  int answered = 0;
  for (int fd : slow) {
    char buf[512] = {0};
    const ssize_t n = ::recv(fd, buf, sizeof buf - 1, 0);
    if (n > 0 && std::string(buf).find(" 408 ") != std::string::npos) ++answered;
    ::close(fd);
  }
  EXPECT_EQ(answered, 48);
}

TEST(Server, ConnectionsPerClientAreCapped) {
  RunningServer srv({}, 2, [](uvbrush::server::HttpOptions& h) {
    h.max_connections_per_client = 8;
    h.cap_loopback_clients = true;  // the test's clients are all on loopback
  });
  std::vector<int> held;
  for (int i = 0; i < 8; ++i) held.push_back(send_raw(srv.port(), "GET / HTTP/1.1\r\n"));
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  const int extra = send_raw(srv.port(), "GET /api/health HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n");
  char buf[512] = {0};
  ASSERT_GT(::recv(extra, buf, sizeof buf - 1, 0), 0);
  EXPECT_NE(std::string(buf).find(" 429 "), std::string::npos) << buf;
  ::close(extra);
  for (int fd : held) ::close(fd);
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  auto c = srv.client();
  const auto r = c.Get("/api/health");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200) << "the count goes down when connections close: " << r->body;
}


TEST(Server, SlowBodiesExpectContinueAndTokenlessUploads) {
  // Review of issue 19: a body over 64 KiB sent at 1 byte/s held a request thread for ever; a
  // token-less or foreign upload reserved its Content-Length and had its body read before the 403;
  // an `Expect: 100-continue` request waited for a body its client held back (408).
  RunningServer srv({}, 30, [](uvbrush::server::HttpOptions& h) {
    h.head_timeout_s = 1;
    h.min_body_rate = 1 << 20;  // a 1 MB body has 1 s + 1 s
  });
  const std::string host = "Host: 127.0.0.1:" + std::to_string(srv.port()) + "\r\n";
  auto c = srv.client();
  const std::string s = new_session(c);
  const std::string token = "X-Uvbrush-Token: " + srv.token() + "\r\n";
  // 4 slow 1 MB uploads (the 16-thread server reads 4 large bodies at once), then a fifth: 429.
  std::vector<int> slow;
  for (int i = 0; i < 4; ++i)
    slow.push_back(send_raw(srv.port(), "POST /api/load?session=" + s + "&name=a.obj HTTP/1.1\r\n" + host + token +
                                            "Content-Type: application/octet-stream\r\nContent-Length: 1000000\r\n\r\nv"));
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  auto reply = [](int fd) {
    char buf[1024] = {0};
    timeval tv{10, 0};
    ::setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
    const ssize_t n = ::recv(fd, buf, sizeof buf - 1, 0);
    return n > 0 ? std::string(buf, static_cast<size_t>(n)) : std::string();
  };
  const int fifth = send_raw(srv.port(), "POST /api/load?session=" + s + "&name=a.obj HTTP/1.1\r\n" + host + token +
                                             "Content-Type: application/octet-stream\r\nContent-Length: 1000000\r\n\r\nv");
  EXPECT_THAT(reply(fifth), testing::HasSubstr(" 429 "));
  ::close(fifth);
  const auto t0 = std::chrono::steady_clock::now();
  EXPECT_EQ(c.Get("/api/health")->status, 200) << "others are served meanwhile";
  // The slow ones are cut at their deadline (1 s + 1 MB at 1 MB/s): the read ends, no answer.
  for (int fd : slow) {
    EXPECT_EQ(reply(fd).find(" 200 "), std::string::npos);
    ::close(fd);
  }
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 5.0);
  // Without the token: 403 at once, nothing reserved, the body never read.
  const int tokenless = send_raw(srv.port(), "POST /api/load?session=" + s + "&name=a.obj HTTP/1.1\r\n" + host +
                                                 "Content-Type: application/octet-stream\r\nContent-Length: 400000000\r\n\r\nv");
  EXPECT_THAT(reply(tokenless), testing::HasSubstr(" 403 "));
  EXPECT_LT(body_json(c.Get("/api/health"))["memory_budget"]["in_use_bytes"].get<std::size_t>(), std::size_t(100) << 20);
  ::close(tokenless);
  // Expect: 100-continue: the head is served at once, the body follows the 100.
  const std::string json_body = R"({"shape": "cube", "n": 2})";
  const int expect = send_raw(srv.port(), "POST /api/generate?session=" + s + " HTTP/1.1\r\n" + host + token +
                                              "Content-Type: application/json\r\nExpect: 100-continue\r\nContent-Length: " +
                                              std::to_string(json_body.size()) + "\r\n\r\n");
  EXPECT_THAT(reply(expect), testing::HasSubstr("100 Continue"));
  ::send(expect, json_body.data(), json_body.size(), MSG_NOSIGNAL);
  EXPECT_THAT(reply(expect), testing::HasSubstr(" 200 "));
  ::close(expect);
}

TEST(Server, ARemoteServerAnswersOnlyItsOwnNames) {
  // Review of issue 19: bound for remote use, the server handed its token to any Host (a DNS
  // rebinding page on the LAN would get it).
  RunningServer srv({}, 2, [](uvbrush::server::HttpOptions& h) {
    h.host = "0.0.0.0";
    h.allowed_hosts = {"workstation.lan"};
  });
  httplib::Client c("127.0.0.1", srv.port());
  const std::string p = std::to_string(srv.port());
  auto r = c.Get("/", {{"Host", "rebind.attacker.example:" + p}});
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 421);
  EXPECT_FALSE(r->has_header("X-Uvbrush-Token"));
  for (const std::string& host : {"127.0.0.1:" + p, "192.168.1.20:" + p, "workstation.lan:" + p, "[::1]:" + p}) {
    r = c.Get("/", {{"Host", host}});
    ASSERT_TRUE(r);
    EXPECT_EQ(r->status, 200) << host;
    EXPECT_TRUE(r->has_header("X-Uvbrush-Token")) << host;
  }
}


TEST(Server, HeadLongLinesPageBodiesAndStrictLengths) {
  // The user test of issue 19: HEAD on API routes was 405; an 8 KiB cookie line a bare 400; a
  // POST to "/" reserved its Content-Length unchecked; "+12", "-1" and two lengths were taken.
  RunningServer srv;
  auto c = srv.client();
  auto r = c.Head("/api/health");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200);
  const std::string host = "Host: 127.0.0.1:" + std::to_string(srv.port()) + "\r\n";
  const std::string token = "X-Uvbrush-Token: " + srv.token() + "\r\n";
  auto reply_to = [&](const std::string& head) {
    const int fd = send_raw(srv.port(), head);
    timeval tv{5, 0};
    ::setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
    char buf[2048] = {0};
    const ssize_t n = ::recv(fd, buf, sizeof buf - 1, 0);
    ::close(fd);
    return n > 0 ? std::string(buf, static_cast<size_t>(n)) : std::string("(no reply)");
  };
  EXPECT_THAT(reply_to("GET /api/health HTTP/1.1\r\n" + host + "Cookie: a=" + std::string(9000, 'z') + "\r\n\r\n"),
              testing::AllOf(testing::StartsWith("HTTP/1.1 431"), testing::HasSubstr("8 KiB")));
  EXPECT_THAT(reply_to("POST / HTTP/1.1\r\nHost: evil.example\r\nContent-Length: 500000000\r\n\r\nx"), testing::StartsWith("HTTP/1.1 421"));
  EXPECT_THAT(reply_to("POST / HTTP/1.1\r\n" + host + "Content-Length: 500000000\r\n\r\nx"), testing::StartsWith("HTTP/1.1 405"));
  EXPECT_THAT(reply_to("GET /index.html HTTP/1.1\r\n" + host + "Content-Length: 500000000\r\n\r\nx"), testing::StartsWith("HTTP/1.1 413"));
  EXPECT_LT(body_json(c.Get("/api/health"))["memory_budget"]["peak_bytes"].get<std::size_t>(), std::size_t(1) << 20);
  for (const char* bad : {"Content-Length: +2\r\n", "Content-Length: -1\r\n", "Content-Length: 2\r\nContent-Length: 5\r\n",
                          "Content-Length: 200000 \r\n", "Content-Length: %32\r\n"})
    EXPECT_THAT(reply_to("POST /api/session HTTP/1.1\r\n" + host + token + "Content-Type: application/json\r\n" + std::string(bad) + "\r\n{}"),
                testing::StartsWith("HTTP/1.1 400"))
        << bad;
  EXPECT_THAT(reply_to("POST /api/session HTTP/1.1\r\n" + host + host + token + "Content-Length: 0\r\n\r\n"), testing::StartsWith("HTTP/1.1 400"));
  EXPECT_THAT(reply_to("GET /" + std::string(9000, 'a') + " HTTP/1.1\r\n" + host + "\r\n"), testing::StartsWith("HTTP/1.1 414"));
  EXPECT_THAT(reply_to("GET /index.html HTTP/1.1\r\n" + host + "Content-Length: 00\r\n\r\n"), testing::StartsWith("HTTP/1.1 200"));
  // Media types are case-insensitive.
  EXPECT_THAT(reply_to("POST /api/session HTTP/1.1\r\n" + host + token + "Content-Type: Application/JSON\r\nContent-Length: 2\r\n\r\n{}"),
              testing::StartsWith("HTTP/1.1 200"));
}


TEST(Server, ATabReplacesItsOwnMeshWithinTheBudget) {
  // Review: the new mesh was reserved while the tab's old one still counted, so a tab holding
  // more than half the budget could never load another (413 "close a tab").
  uvbrush::server::ApiOptions o;
  o.memory_budget_bytes = std::size_t(200) << 20;
  RunningServer srv(o);
  auto c = srv.client();
  const std::string s = new_session(c);
  for (int i = 0; i < 3; ++i) {
    const auto r = c.Post(("/api/generate?session=" + s).c_str(), R"({"shape": "torus", "n": 260})", kJson);  // 104 MB
    ASSERT_TRUE(r);
    EXPECT_EQ(r->status, 200) << i << ": " << r->body;
  }
  EXPECT_EQ(body_json(c.Get("/api/health"))["memory_budget"]["in_use_bytes"], std::size_t(260) * 260 * uvbrush::server::kSessionBytesPerFace);
}

TEST(MemoryBudget, HoldsMoveTakeAndReleaseTheirCategory) {
  uvbrush::server::MemoryBudget b(1000);
  int status = 0;
  std::string why;
  {
    uvbrush::server::MemoryBudget::Hold r = b.try_reserve(100, "r", &status, &why, true);
    uvbrush::server::MemoryBudget::Hold moved(std::move(r));
    EXPECT_EQ(b.resident(), 100u);
  }
  EXPECT_EQ(b.resident(), 0u) << "a moved resident hold releases its category";
  EXPECT_EQ(b.in_use(), 0u);
  uvbrush::server::MemoryBudget::Hold job = b.try_reserve(600, "job", &status, &why);
  uvbrush::server::MemoryBudget::Hold kept = job.take(200);
  EXPECT_EQ(b.resident(), 200u);
  EXPECT_EQ(b.in_use(), 600u);
  EXPECT_FALSE(b.try_reserve(500, "x", &status, &why).bytes());
  EXPECT_EQ(status, 429);
  EXPECT_FALSE(b.try_reserve(900, "x", &status, &why).bytes());
  EXPECT_EQ(status, 413) << why;
  // 600 in use; 500 more only fit when the 200 resident bytes it replaces do not count.
  EXPECT_EQ(b.try_reserve(500, "swap", &status, &why, true, 200).bytes(), 500u);
  EXPECT_EQ(b.resident(), 200u) << "a hold that is released at once leaves the category as it was";
  job.release();
  kept.release();
  EXPECT_EQ(b.in_use(), 0u);
  EXPECT_EQ(b.resident(), 0u);
}

}  // namespace
