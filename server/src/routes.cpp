// The route table (method, path, what it needs, handler) and the synchronous handlers.

#include <malloc.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <thread>
#include <vector>

#include <tbb/task_arena.h>

#include "api_impl.h"
#include "uvbrush/errors.h"
#include "uvbrush/io/image_io.h"
#include "uvbrush/io/json.h"
#include "uvbrush/io/mesh_io.h"
#include "uvbrush/io/selection.h"
#include "uvbrush/mesh/connectivity.h"
#include "uvbrush/mesh/generate.h"
#include "uvbrush/pipeline/project.h"

namespace uvbrush::server {

using namespace detail;

RegionSets Api::Impl::parse_selection(const Session& s, const json& sel) {
  RegionSets sets;
  try {
    sets = io::selection_from_json(sel, "selection");  // no dump(): a deep value must not recurse
    s.project->check_regions(sets);
  } catch (const IoError& e) {
    throw HttpError(400, e.what());
  } catch (const InvalidInput& e) {
    throw HttpError(400, e.what());
  }
  return sets;
}

json Api::Impl::state_json(const Session& s) const {
  json j;
  j["session"] = s.id;
  j["model"] = s.model ? s.model->info : json(nullptr);
  j["initial"] = s.initial_summary;
  // "assisted" is the last assisted map (any solver or the preview); "slots" keeps each one.
  j["assisted"] = s.assisted ? s.summary_of(*s.assisted) : json(nullptr);
  j["assisted_slot"] = s.assisted ? json(to_string(*s.assisted)) : json(nullptr);
  json slots = json::object();
  if (s.initial_summary.is_object()) slots["initial"] = s.initial_summary;
  for (const auto& [k, v] : s.summaries) slots[to_string(k)] = v;
  j["slots"] = slots;
  json rm = json::object();
  for (const auto& [k, v] : s.remeshes) rm[to_string(k)] = v;
  if (s.assisted && s.remeshes.count(*s.assisted)) rm["assisted"] = s.remeshes.at(*s.assisted);
  j["remesh"] = rm;
  j["job"] = job_json(s.job);
  j["selection"] = {{"adjust", s.selection.adjust.size()}, {"fixed", s.selection.fixed.size()}};
  return j;
}

// The spring re-solve for the current strokes, synchronously (tens of ms on fandisk).
ApiResponse Api::Impl::preview(Session& s, json body) {
  const auto t0 = Clock::now();
  const auto initial = s.project->initial();
  if (!initial) throw HttpError(409, "run the initial map first");
  if (body.contains("selection")) {
    s.selection = parse_selection(s, body["selection"]);
    body.erase("selection");
  }
  // "colours": false leaves out the per-face stretch and density (0.8 MB of 2.8 at 86k faces) when
  // the views do not colour by them.
  // "compact": true sends the wedge UVs only (2 floats per wedge instead of 6 per face: a sixth at
  // 100k faces); the client expands them with the initial map's uv_faces (the preview keeps them).
  bool colours = true, compact = false;
  for (const char* key : {"colours", "compact"})
    if (body.contains(key)) {
      if (!body[key].is_boolean()) throw HttpError(400, std::string(key) + ": expected true or false");
      (std::string(key) == "colours" ? colours : compact) = body[key].get<bool>();
      body.erase(key);
    }
  allow_keys(body, {"strength"});
  AssistOptions o = options_from([&] { return io::assist_options_from_json(body); });
  o.solver = AssistSolver::Spring;
  const double parse_ms = ms_since(t0);
  // One thread: the browser drawing the stroke shares the machine, and a two-thread solve waiting on
  // a busy core took 110-170 ms on armadillo where one thread takes 63 ms (52-76 ms with both
  // cores idle; measured with a CPU hog beside the server).
  std::shared_ptr<const AssistResult> r;
  tbb::task_arena one_thread(1);
  one_thread.execute([&] { r = s.project->preview(s.selection, o.strength); });
  const double core_ms = ms_since(t0) - parse_ms;
  s.assisted = MapSlot::Preview;
  json& summary = s.summaries[MapSlot::Preview];
  summary = assist_summary(*r, *initial, o);
  summary["preview"] = true;
  s.remeshes.erase(MapSlot::Preview);
  s.remesh_kept.erase(MapSlot::Preview);
  const double solve_ms = ms_since(t0);
  Frame frame(json{{"metrics", summary}});
  if (compact) {
    add_wedge_uv(frame, r->uv);
    if (colours) add_uv_arrays(frame, initial->mesh, r->uv, true);  // (the colours ride with the full arrays)
  } else {
    add_uv_arrays(frame, initial->mesh, r->uv, colours);
  }
  frame.set("server_ms", {{"parse", parse_ms}, {"core", core_ms}, {"solve", solve_ms}, {"total", ms_since(t0)}});  // the client shows where a preview's time goes
  return frame.response();
}

ApiResponse Api::Impl::export_file(Session& s, const ApiRequest& req) {
  const auto param = [&](const char* k, const std::string& d) {
    const auto it = req.params.find(k);
    return it == req.params.end() ? d : it->second;
  };
  const std::string what = param("what", "obj"), which = param("which", "initial");
  if (what != "selection") (void)s.slot_of_which(which);  // a bad word is refused before anything else
  std::string stem = s.model->name;
  if (const auto dot = stem.find_last_of('.'); dot != std::string::npos) stem = stem.substr(0, dot);
  ApiResponse r;
  r.content_type = "application/octet-stream";
  if (what == "selection") {
    r.content_type = "application/json";
    r.body = io::selection_json(s.selection);
    r.filename = stem + "_selection.json";
    return r;
  }
  if (what == "obj") {
    const auto initial = s.project->initial();
    if (!initial) throw HttpError(409, "run the initial map first");
    const UvMap uv = s.project->uv(s.slot_of_which(which));
    r.content_type = "text/plain";
    r.body = io::obj_text(initial->mesh, &uv);
    r.filename = stem + "_" + which + ".obj";
    return r;
  }
  if (what == "remesh" || what == "gi_png") {
    if (!s.remeshes.count(s.slot_of_which(which))) throw HttpError(409, "compute the " + which + " remesh first");
    const auto rm = s.project->last_remesh(s.slot_of_which(which));
    if (!rm) throw HttpError(409, "compute the " + which + " remesh first");
    const int n = rm->remesh.image.n;
    if (what == "remesh") {
      r.content_type = "text/plain";
      r.body = io::obj_text(rm->remesh.stitched, nullptr);
      r.filename = stem + "_remesh_" + which + "_" + std::to_string(n) + ".obj";
    } else {
      r.content_type = "image/png";
      r.body = io::geometry_image_png(rm->remesh.image);
      r.filename = stem + "_gi_" + which + "_" + std::to_string(n) + ".png";
    }
    return r;
  }
  throw HttpError(400, "what: '" + what + "' is not obj, remesh, gi_png or selection");
}

namespace {

/// What a route needs before its handler runs (checked in this order).
enum Needs : unsigned { kSession = 1, kModel = 2, kIdle = 4 };

using Handler =
    std::function<ApiResponse(Api::Impl&, const std::shared_ptr<Api::Session>&, const ApiRequest&)>;

struct Route {
  const char* method;
  const char* path;
  unsigned needs;
  Handler handler;
};

std::string param_or(const ApiRequest& req, const char* key, const std::string& def) {
  const auto it = req.params.find(key);
  return it == req.params.end() ? def : it->second;
}

const std::vector<Route>& route_table() {
  using S = std::shared_ptr<Api::Session>;
  using I = Api::Impl;
  static const std::vector<Route> table = {
      {"GET", "/api/health", 0,
       [](I& api, const S&, const ApiRequest&) {
         std::lock_guard lock(api.mutex);
         return json_response({{"ok", true},
                               {"sessions", api.sessions.size()},
                               {"jobs", api.running.load()},
                               {"rss_bytes", resident_bytes()},
                               {"peak_rss_bytes", peak_resident_bytes()},
                               {"memory_budget", {{"limit_bytes", api.budget.limit()},
                                                  {"in_use_bytes", api.budget.in_use()},
                                                  {"peak_bytes", api.budget.peak()}}}});
       }},
      {"POST", "/api/session", 0,
       [](I& api, const S&, const ApiRequest&) {
         const auto s = api.create_session();
         std::lock_guard lock(s->mutex);
         return json_response(api.state_json(*s));
       }},
      {"DELETE", "/api/session", 0,
       [](I& api, const S&, const ApiRequest& req) {
         // A tab that closes gives its memory back (the UI sends this on pagehide).
         std::shared_ptr<Api::Session> gone;
         {
           const auto sp = api.find_session(req);
           std::lock_guard lock(api.mutex);
           api.sessions.erase(sp->id);
           gone = sp;
         }
         {
           std::lock_guard sl(gone->mutex);
           if (gone->job.cancel) gone->job.cancel->store(true);
         }
         gone.reset();
         ::malloc_trim(0);
         return json_response({{"deleted", true}});
       }},
      {"GET", "/api/state", kSession,
       [](I& api, const S& s, const ApiRequest&) { return json_response(api.state_json(*s)); }},
      {"GET", "/api/job", kSession,
       [](I&, const S& s, const ApiRequest&) {
         return json_response(Api::Impl::job_json(s->job));
       }},
      {"POST", "/api/job/cancel", kSession,
       [](I&, const S& s, const ApiRequest&) {
         if (s->job.state == "running" && s->job.cancel) s->job.cancel->store(true);
         return json_response(Api::Impl::job_json(s->job));
       }},
      {"POST", "/api/load", kSession | kIdle,
       [](I& api, const S& s, const ApiRequest& req) {
         if (req.body.size() > api.options.max_upload_bytes)
           throw HttpError(413, "upload too large (" + std::to_string(req.body.size()) +
                                    " bytes, limit " +
                                    std::to_string(api.options.max_upload_bytes) + ")");
         std::string name = param_or(req, "name", "");
         if (const auto slash = name.find_last_of("/\\"); slash != std::string::npos)
           name = name.substr(slash + 1);  // a name, never a path
         if (name.empty() || name.size() > 255)
           throw HttpError(400, "missing or too long ?name= (the file name gives the format)");
         // The face count the file announces is checked before parsing (a 496 MB OBJ took 2.65 GB
         // to parse before the limit refused it), and the parse is reserved in the memory budget.
         if (const long faces = io::announced_faces(req.body, name); faces > api.options.max_faces)
           throw HttpError(413, name + ": " + std::to_string(faces) + " faces, more than this server's limit of " +
                                    std::to_string(api.options.max_faces));
         MemoryBudget::Hold parse = api.reserve(req.body.size() * kParseBytesPerUploadByte, "reading this upload");
         auto model = make_model(io::load_mesh_bytes(req.body, name), name, api.options.max_faces);
         parse.release();  // the parse is over: its room goes to the mesh
         MemoryBudget::Hold resident =
             api.reserve(static_cast<std::size_t>(model->mesh.n_faces()) * kSessionBytesPerFace, "this mesh", true, s->resident_bytes());
         s->reset_model(std::move(model));
         s->resident = std::move(resident);
         return json_response(api.state_json(*s));
       }},
      {"POST", "/api/generate", kSession | kIdle,
       [](I& api, const S& s, const ApiRequest& req) {
         const json body = parse_body(req, api.options.max_json_bytes);
         allow_keys(body, {"shape", "n"});
         const std::string shape =
             get_string(body, "shape", "cube", {"cube", "torus", "sphere", "grid"});
         const int n = get_int(body, "n", 30, shape == "torus" ? 3 : 1, 400);
         io::LoadedMesh m;
         m.format = "generated";
         m.mesh = shape == "cube"    ? generate_cube(n)
                  : shape == "torus" ? generate_torus(n)
                  : shape == "grid"  ? generate_grid(n)
                                     : generate_sphere(n);
         MemoryBudget::Hold resident =
             api.reserve(static_cast<std::size_t>(m.mesh.n_faces()) * kSessionBytesPerFace, "this mesh", true, s->resident_bytes());
         s->reset_model(make_model(std::move(m), shape + "_" + std::to_string(n) + ".obj",
                                   api.options.max_faces));
         s->resident = std::move(resident);
         return json_response(api.state_json(*s));
       }},
      {"GET", "/api/geometry", kSession | kModel,
       [](I&, const S& s, const ApiRequest&) {
         const auto initial = s->project->initial();  // one snapshot: mesh and ids of the same map
         const TriMesh& d = initial ? initial->mesh : s->project->mesh();
         Frame frame(json{{"name", s->model->name},
                          {"vertices", d.n_vertices()},
                          {"faces", d.n_faces()},
                          {"input_faces", s->model->mesh.n_faces()}});
         frame.f32("positions", positions_f32(d));
         frame.u32("faces", faces_u32(d));
         const std::vector<int> fi = s->project->input_faces_of_map(initial.get());
         frame.i32("face_input", std::vector<std::int32_t>(fi.begin(), fi.end()));
         return frame.response();
       }},
      {"GET", "/api/grids", kSession | kModel,
       [](I& api, const S& s, const ApiRequest& req) {
         const auto initial = s->project->initial();
         if (!initial) throw HttpError(409, "run the initial map first");
         if (!s->initial_summary.is_object())
           throw HttpError(409, "the initial map is not ready yet");
         if (s->initial_summary.value("domain", "square") != "square")
           throw HttpError(409, "geometry images need a square map");
         const GridSupport g = s->project->grid_support();
         json j = io::to_json(g);
         const int largest = api.largest_remesh_grid();  // what --max-faces and the memory budget allow
         j["max_grid"] = std::min(g.max_grid, largest);
         j["suggested"] = g.suggested(std::min(1025, largest));
         if (const auto it = req.params.find("n"); it != req.params.end()) {
           int n = 0;
           std::size_t used = 0;
           try {
             n = std::stoi(it->second, &used);
           } catch (const std::exception&) {
             used = 0;
           }
           if (used == 0 || used != it->second.size())
             throw HttpError(400, "n: '" + it->second + "' is not an integer");
           if (n < kMinGrid || n > api.options.max_grid)
             throw HttpError(400, "n: " + std::to_string(n) + " is outside [2, " +
                                      std::to_string(api.options.max_grid) + "]");
           j["n"] = n;
           j["fit"] = to_string(g.fit(n));
           j["allowed"] = n <= largest;  // this server makes it (--max-faces, memory budget)
         }
         return json_response(j);
       }},
      {"POST", "/api/sharp", kSession | kModel,
       [](I& api, const S& s, const ApiRequest& req) {
         const json body = parse_body(req, api.options.max_json_bytes);
         allow_keys(body, {"angle"});
         const double angle = get_number(body, "angle", 30, 0, 180);
         return json_response({{"adjust", s->project->sharp_faces(angle)}});
       }},
      {"GET", "/api/selection", kSession | kModel,
       [](I&, const S& s, const ApiRequest&) {
         return json_response(json::parse(io::selection_json(s->selection)));
       }},
      {"POST", "/api/selection", kSession | kModel,
       [](I& api, const S& s, const ApiRequest& req) {
         s->selection = Api::Impl::parse_selection(*s, parse_body(req, api.options.max_json_bytes));
         return json_response(json::parse(io::selection_json(s->selection)));
       }},
      {"POST", "/api/jobs/param", kSession | kModel | kIdle,
       [](I& api, const S& s, const ApiRequest& req) {
         return json_response(api.param_job(s, parse_body(req, api.options.max_json_bytes)), 202);
       }},
      {"POST", "/api/jobs/assist", kSession | kModel | kIdle,
       [](I& api, const S& s, const ApiRequest& req) {
         return json_response(api.assist_job(s, parse_body(req, api.options.max_json_bytes)), 202);
       }},
      {"POST", "/api/jobs/remesh", kSession | kModel | kIdle,
       [](I& api, const S& s, const ApiRequest& req) {
         return json_response(api.remesh_job(s, parse_body(req, api.options.max_json_bytes)), 202);
       }},
      {"POST", "/api/preview", kSession | kModel | kIdle,
       [](I& api, const S& s, const ApiRequest& req) {
         return api.preview(*s, parse_body(req, api.options.max_json_bytes));
       }},
      {"GET", "/api/uv", kSession | kModel,
       [](I&, const S& s, const ApiRequest& req) {
         const std::string which = param_or(req, "which", "initial");
         const MapSlot slot = s->slot_of_which(which);  // a bad word first
         const auto initial = s->project->initial();
         if (!initial) throw HttpError(409, "run the initial map first");
         // One snapshot: the initial map's own UVs, or an assisted map of this initial map (a param
         // job publishes its map before the session's summaries change).
         UvMap uv = initial->uv;
         if (slot != MapSlot::Initial) {
           const auto a = s->project->assisted(slot);
           if (!a || a->uv.F_uv.rows() != initial->mesh.n_faces())
             throw HttpError(409, "the " + which + " map changed meanwhile; ask again");
           uv = a->uv;
         }
         Frame frame(json{{"which", which}, {"slot", to_string(slot)}, {"metrics", s->summary_of(slot)}});
         add_uv_arrays(frame, initial->mesh, uv);
         if (slot == MapSlot::Initial) {
           add_seam_arrays(frame, initial->mesh, uv);  // every slot has the initial map's cut
           add_uv_faces(frame, uv);                    // and its UV faces (compact previews)
         }
         return frame.response();
       }},
      {"GET", "/api/remesh", kSession | kModel,
       [](I&, const S& s, const ApiRequest& req) {
         const std::string which = param_or(req, "which", "initial");
         const auto summary = s->remeshes.find(s->slot_of_which(which));
         if (summary == s->remeshes.end())
           throw HttpError(409, "compute the " + which + " remesh first");
         const auto rm = s->project->last_remesh(summary->first);
         if (!rm) throw HttpError(409, "compute the " + which + " remesh first");
         const TriMesh& m = rm->remesh.stitched;
         Frame frame(json{{"which", which}, {"summary", summary->second}});
         frame.f32("positions", positions_f32(m));
         frame.u32("faces", faces_u32(m));
         return frame.response();
       }},
      {"GET", "/api/export", kSession | kModel,
       [](I& api, const S& s, const ApiRequest& req) { return api.export_file(*s, req); }},
  };
  return table;
}

}  // namespace

ApiResponse Api::Impl::route(const ApiRequest& req) {
  const Route* hit = nullptr;
  bool known_path = false;
  for (const Route& r : route_table())
    if (req.path == r.path) {
      known_path = true;
      if (req.method == r.method) {
        hit = &r;
        break;
      }
    }
  if (!known_path) throw HttpError(404, "no such route: " + req.path);
  if (!hit) throw HttpError(405, req.method + " is not allowed on " + req.path);
  if (!(hit->needs & kSession)) return hit->handler(*this, nullptr, req);
  const auto s = find_session(req);
  std::lock_guard lock(s->mutex);
  s->last_used = Clock::now();
  if (hit->needs & kModel) require_model(*s);
  if (hit->needs & kIdle) require_idle(*s);
  return hit->handler(*this, s, req);
}

}  // namespace uvbrush::server
