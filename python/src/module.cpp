// The Python module `uvbrush`: numpy in, numpy out, over the core Project. Every rule, default
// and range is the core's (options go through io::*_options_from_json, the keys of the CLI's
// flags); this file only converts arrays, releases the GIL and words errors.
#include <pybind11/eval.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <limits>
#include <mutex>

#include "uvbrush/errors.h"
#include "uvbrush/io/json.h"
#include "uvbrush/io/mesh_io.h"
#include "uvbrush/io/selection.h"
#include "uvbrush/mesh/generate.h"
#include "uvbrush/metrics/hausdorff.h"
#include "uvbrush/pipeline/project.h"
#include "uvbrush/process_tuning.h"

namespace py = pybind11;
using namespace uvbrush;

namespace {

// ---------------------------------------------------------------- arrays

using DoubleArray = py::array_t<double, py::array::c_style>;
using IntArray = py::array_t<int32_t, py::array::c_style>;

Eigen::MatrixX3d positions_from(const py::handle& obj, const char* name) {
  py::array a = py::array::ensure(obj);
  if (!a || a.ndim() != 2 || a.shape(1) != 3)
    throw InvalidInput(std::string(name) + ": expected an n x 3 array of positions");
  if (a.dtype().kind() != 'f' && a.dtype().kind() != 'i' && a.dtype().kind() != 'u')
    throw InvalidInput(std::string(name) + ": positions must be numbers, not dtype " + std::string(py::str(a.dtype())));
  const auto d = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(a);
  if (!d) throw InvalidInput(std::string(name) + ": positions cannot be converted to float64");
  Eigen::MatrixX3d V(d.shape(0), 3);
  const auto r = d.unchecked<2>();
  for (py::ssize_t i = 0; i < d.shape(0); ++i)
    for (int k = 0; k < 3; ++k) V(i, k) = r(i, k);
  return V;
}

void require_integers(const py::array& a, const char* name) {
  if (a.dtype().kind() != 'i' && a.dtype().kind() != 'u' && a.size() > 0)
    throw InvalidInput(std::string(name) + ": indices must be integers, not dtype " + std::string(py::str(a.dtype())));
}

int checked_index(long long v, const char* name) {
  if (v < std::numeric_limits<int>::min() || v > std::numeric_limits<int>::max())
    throw InvalidInput(std::string(name) + ": index " + std::to_string(v) + " does not fit in 32 bits");
  return static_cast<int>(v);
}

Eigen::MatrixX3i faces_from(const py::handle& obj, const char* name) {
  py::array a = py::array::ensure(obj);
  if (!a || a.ndim() != 2 || a.shape(1) != 3)
    throw InvalidInput(std::string(name) + ": expected an m x 3 array of vertex indices (triangles)");
  require_integers(a, name);
  const auto d = py::array_t<long long, py::array::c_style | py::array::forcecast>::ensure(a);
  Eigen::MatrixX3i F(d.shape(0), 3);
  const auto r = d.unchecked<2>();
  for (py::ssize_t i = 0; i < d.shape(0); ++i)
    for (int k = 0; k < 3; ++k) F(i, k) = checked_index(r(i, k), name);
  return F;
}

std::vector<int> ids_from(const py::handle& obj, const char* name) {
  if (obj.is_none()) return {};
  py::array a = py::array::ensure(obj);
  if (!a || a.ndim() > 1) throw InvalidInput(std::string(name) + ": expected a list of face ids");
  require_integers(a, name);
  const auto d = py::array_t<long long, py::array::c_style | py::array::forcecast>::ensure(a);
  std::vector<int> out(static_cast<size_t>(d.size()));
  for (py::ssize_t i = 0; i < d.size(); ++i) out[i] = checked_index(d.data()[i], name);
  return out;
}

template <typename Derived>
py::array to_numpy(const Eigen::DenseBase<Derived>& m) {
  using Scalar = typename Derived::Scalar;
  py::array_t<Scalar, py::array::c_style> out({static_cast<py::ssize_t>(m.rows()), static_cast<py::ssize_t>(m.cols())});
  auto w = out.template mutable_unchecked<2>();
  for (Eigen::Index i = 0; i < m.rows(); ++i)
    for (Eigen::Index k = 0; k < m.cols(); ++k) w(i, k) = m(i, k);
  return out;
}

py::array to_numpy(const std::vector<int>& v) {
  IntArray out(static_cast<py::ssize_t>(v.size()));
  std::copy(v.begin(), v.end(), out.mutable_data());
  return out;
}

/// Per-corner UVs as an (m, 3, 2) array.
py::array corner_uvs(const UvMap& uv) {
  DoubleArray out({static_cast<py::ssize_t>(uv.F_uv.rows()), py::ssize_t(3), py::ssize_t(2)});
  auto w = out.mutable_unchecked<3>();
  for (Eigen::Index f = 0; f < uv.F_uv.rows(); ++f)
    for (int k = 0; k < 3; ++k)
      for (int c = 0; c < 2; ++c) w(f, k, c) = uv.uv(uv.F_uv(f, k), c);
  return out;
}

/// str, bytes or any os.PathLike.
std::string path_of(const py::object& p) {
  try {
    const py::object s = py::module_::import("os").attr("fsdecode")(p);
    return py::cast<std::string>(s);
  } catch (const py::error_already_set&) {
    throw InvalidInput("path: expected a str or os.PathLike");
  }
}

TriMesh mesh_from(const py::handle& V, const py::handle& F) { return TriMesh{positions_from(V, "V"), faces_from(F, "F")}; }

// ---------------------------------------------------------------- JSON <-> Python

// Module-lifetime Python objects, set at import (with the GIL) and never released: destroying them
// at exit would need the GIL, which is gone by then.
py::handle g_json_dumps, g_json_loads, g_to_builtin;

py::object to_python(const nlohmann::json& j) {
  return g_json_loads(j.dump());
}


/// json.dumps with numpy arrays and scalars as lists and numbers; NaN / Inf are refused.
std::string dumps(const py::handle& obj) {
  try {
    return py::cast<std::string>(g_json_dumps(obj, py::arg("default") = g_to_builtin, py::arg("allow_nan") = false));
  } catch (const py::error_already_set& e) {
    throw InvalidOption(std::string("options: ") + (e.matches(PyExc_ValueError) ? "NaN or Inf is not a valid value" : e.what()));
  }
}

/// Keyword arguments as the JSON options object the core parses (unknown keys are refused there).
nlohmann::json options_json(const py::kwargs& kw) {
  if (!kw || kw.size() == 0) return nlohmann::json::object();
  return nlohmann::json::parse(dumps(kw));
}

/// Named R_a groups [{"name", "faces", "adjust_ratio"}, ...] (faces: ids or a numpy array), parsed
/// as the selection JSON's "groups".
std::vector<AdjustGroup> groups_from(const py::object& g) {
  if (g.is_none()) return {};
  if (!py::isinstance<py::list>(g) && !py::isinstance<py::tuple>(g))
    throw InvalidInput("groups: expected a list of dicts {'name': ..., 'faces': [...], 'adjust_ratio': R}");
  try {
    return io::selection_from_json(nlohmann::json{{"groups", nlohmann::json::parse(dumps(g))}}, "groups").groups;
  } catch (const IoError& e) {  // a bad argument, not a file
    throw InvalidInput(e.what());
  }
}

nlohmann::json options_json(const py::object& d) {
  if (d.is_none()) return nlohmann::json::object();
  if (!py::isinstance<py::dict>(d)) throw InvalidOption("param_options: expected a dict");
  return nlohmann::json::parse(dumps(d));
}

// ---------------------------------------------------------------- errors

std::string python_hint(Hint h) {
  switch (h) {
    case Hint::None: return "";
    case Hint::CircleDomain: return " (try domain='circle')";
    case Hint::AllowInsertion: return " (drop insert=False to let uvbrush split such edges)";
    case Hint::LargerGrid:
    case Hint::LargerRemeshGrid: return " (use a larger grid)";
    case Hint::AutoLuBackend: return " (use lu='auto')";
  }
  return "";
}

// Module-lifetime classes, held as handles (never decref'd at exit, when the GIL is gone).
py::handle g_error, g_invalid_input, g_invalid_option, g_file_error, g_solver_error;

py::handle make_exception(py::module_& m, const char* name, py::tuple bases, const char* doc) {
  py::dict ns;
  ns["__doc__"] = doc;
  ns["__module__"] = "uvbrush";
  py::object cls = py::module_::import("builtins").attr("type")(name, bases, ns);
  m.attr(name) = cls;
  return cls.release();
}

// ---------------------------------------------------------------- the bound types

/// A core Project shared by the Python Project and every Map taken from it; `mu` serialises the
/// mutating calls (the core's contract), taken with the GIL released.
struct Shared {
  explicit Shared(TriMesh m) : project(std::move(m)) {}
  Project project;
  std::mutex mu;
};

struct PyMap {
  std::shared_ptr<Shared> shared;
  MapSlot slot = MapSlot::Initial;
  std::shared_ptr<const ParamResult> initial;
  std::shared_ptr<const AssistResult> assisted;  // null for the initial map
  std::vector<std::string> warnings;             // of the project when an initial map was taken

  const UvMap& uv() const { return assisted ? assisted->uv : initial->uv; }
  /// Output vertex (UV row) -> input vertex; -1 for vertices that vertex insertion added.
  std::vector<int> vmapping() const {
    const UvMap& m = uv();
    std::vector<int> out(static_cast<size_t>(m.uv.rows()), -1);
    const int n_input = static_cast<int>(shared->project.input().V.rows());
    for (Eigen::Index f = 0; f < m.F_uv.rows(); ++f)
      for (int k = 0; k < 3; ++k) {
        const int v = initial->mesh.F(f, k);
        out[m.F_uv(f, k)] = v < n_input ? v : -1;
      }
    return out;
  }
  Eigen::MatrixX3d vertices() const {
    const UvMap& m = uv();
    Eigen::MatrixX3d out(m.uv.rows(), 3);
    for (Eigen::Index f = 0; f < m.F_uv.rows(); ++f)
      for (int k = 0; k < 3; ++k) out.row(m.F_uv(f, k)) = initial->mesh.V.row(initial->mesh.F(f, k));
    return out;
  }
  nlohmann::json report() const {
    return assisted ? io::to_json(*assisted, *initial, assisted->options) : io::to_json(*initial, initial->options);
  }
  /// Throws when the project has mapped again since (its remesh would be of another map).
  void require_current() const {
    const bool current = shared->project.initial() == initial && (!assisted || shared->project.assisted(slot) == assisted);
    if (!current)
      throw InvalidInput(std::string("this ") + to_string(slot) +
                         " map is no longer the project's current one (it mapped or assisted again since)");
  }
};

struct PyRemesh {
  std::shared_ptr<const RemeshReport> report;
  py::tuple as_tuple() const {
    return py::make_tuple(to_numpy(report->remesh.stitched.V), to_numpy(report->remesh.stitched.F),
                          corner_uvs(report->remesh.stitched_uv));
  }
};

std::shared_ptr<Shared> new_shared(TriMesh mesh) {
  py::gil_scoped_release nogil;
  return std::make_shared<Shared>(std::move(mesh));
}

PyMap map_of(const std::shared_ptr<Shared>& sh, const ParamOptions& o) {
  PyMap r{sh, MapSlot::Initial, nullptr, nullptr, {}};
  py::gil_scoped_release nogil;
  std::lock_guard<std::mutex> lock(sh->mu);
  r.initial = sh->project.map(o);
  r.warnings = sh->project.warnings();
  return r;
}

/// `expected_initial`, when given, must still be the project's initial map (checked under the lock).
PyMap assist_of(const std::shared_ptr<Shared>& sh, const RegionSets& sets, const AssistOptions& o,
                const std::shared_ptr<const ParamResult>& expected_initial = nullptr) {
  PyMap r{sh, slot_of(o.solver), nullptr, nullptr, {}};
  py::gil_scoped_release nogil;
  std::lock_guard<std::mutex> lock(sh->mu);
  sh->project.check_regions(sets);
  r.initial = sh->project.initial();
  if (!r.initial) throw InvalidInput("the project has no initial map yet: call map() first");
  if (expected_initial && r.initial != expected_initial)
    throw InvalidInput("init: its project has mapped again since; pass its current initial map");
  r.assisted = sh->project.assist(sets, o);
  return r;
}

PyRemesh remesh_of(const PyMap& m, const py::kwargs& kw) {
  RemeshOptions o = io::remesh_options_from_json(options_json(kw));
  check_options(o);
  py::gil_scoped_release nogil;
  std::lock_guard<std::mutex> lock(m.shared->mu);
  m.require_current();
  return PyRemesh{m.shared->project.remesh(m.slot, o, m.assisted ? m.assisted->regions : RegionSets{})};
}

struct PyProject {
  std::shared_ptr<Shared> shared;
};

}  // namespace

PYBIND11_MODULE(uvbrush, m) {
  m.doc() =
      "uvbrush: user-assisted parameterization of triangle meshes. Maps a mesh onto the unit square\n"
      "(or circle), re-parameterizes painted regions (R_a more resolution, R_f unchanged) and\n"
      "remeshes it as a geometry image. Options are the CLI's flags with '_' for '-'.";
  m.attr("__version__") = UVBRUSH_VERSION;
  g_json_dumps = py::object(py::module_::import("json").attr("dumps")).release();
  g_json_loads = py::object(py::module_::import("json").attr("loads")).release();
  g_to_builtin = py::object(py::eval("lambda o: o.tolist() if hasattr(o, 'tolist') else str(o)")).release();
  m.def("tune_process", [] { tune_allocator_for_factorizations(); },
        "Opt-in process tuning of the CLI (glibc malloc keeps large freed blocks; OpenBLAS one thread). Changes the\n"
        "whole interpreter: call it in scripts that run many maps, not in a host application.");

  g_error = make_exception(m, "Error", py::make_tuple(py::handle(PyExc_Exception)), "Any uvbrush error.");
  g_invalid_input = make_exception(m, "InvalidInput", py::make_tuple(g_error, py::handle(PyExc_ValueError)),
                                   "The mesh, a selection or an option is not usable (CLI exit 2 or 3).");
  g_invalid_option = make_exception(m, "InvalidOption", py::make_tuple(g_invalid_input),
                                    "An option is unknown or out of its range (CLI exit 2).");
  g_file_error = make_exception(m, "FileError", py::make_tuple(g_error, py::handle(PyExc_OSError)),
                                "A file cannot be read, parsed or written (CLI exit 4).");
  g_solver_error = make_exception(m, "SolverError", py::make_tuple(g_error, py::handle(PyExc_RuntimeError)),
                                  "A solve failed (CLI exit 5).");
  py::register_local_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const InvalidOption& e) {
      PyErr_SetString(g_invalid_option.ptr(), (e.what() + python_hint(e.hint)).c_str());
    } catch (const InvalidInput& e) {
      PyErr_SetString(g_invalid_input.ptr(), (e.what() + python_hint(e.hint)).c_str());
    } catch (const IoError& e) {
      PyErr_SetString(g_file_error.ptr(), e.what());
    } catch (const SolverFailure& e) {
      PyErr_SetString(g_solver_error.ptr(), (e.what() + python_hint(e.hint)).c_str());
    } catch (const nlohmann::json::exception& e) {
      PyErr_SetString(g_invalid_option.ptr(), e.what());
    }
  });

  m.def("defaults", [] {
    return to_python({{"param", io::to_json(ParamOptions{})},
                      {"assist", io::to_json(AssistOptions{})},
                      {"remesh", io::to_json(RemeshOptions{})},
                      {"grid_min", kMinGrid},
                      {"grid_max", kMaxGrid}});
  }, "The core's default options (the keys the functions take) and the grid-size range.");

  // ---- files
  m.def(
      "load",
      [](const py::object& p) {
        const std::string path = path_of(p);
        io::LoadedMesh l;
        {
          py::gil_scoped_release nogil;
          l = io::load_mesh(path);
        }
        return py::make_tuple(to_numpy(l.mesh.V), to_numpy(l.mesh.F));
      },
      py::arg("path"),
      "Reads OBJ, OFF, PLY, STL, glTF or GLB -> (V float64 n x 3, F int32 m x 3); polygons are fan-triangulated.");
  m.def(
      "generate",
      [](const std::string& shape, int n) {
        const TriMesh t = generate_shape(shape, n);
        return py::make_tuple(to_numpy(t.V), to_numpy(t.F));
      },
      py::arg("shape"), py::arg("n") = kDefaultShapeResolution,
      "A built-in shape -> (V, F): cube (n = 30: the thesis's 5402-vertex Cube), torus, sphere or grid.");
  m.def(
      "save",
      [](const py::object& p, const py::object& V, const py::object& F, const py::object& uv, const py::object& uv_faces) {
        const std::string path = path_of(p);
        const TriMesh mesh = mesh_from(V, F);
        std::optional<UvMap> map;
        if (!uv.is_none()) {
          py::array a = py::array::ensure(uv);
          if (!a || a.ndim() != 2 || a.shape(1) != 2) throw InvalidInput("uv: expected a k x 2 array");
          const auto d = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(a);
          if (!d) throw InvalidInput("uv: cannot be converted to float64");
          map = UvMap{Eigen::MatrixX2d(d.shape(0), 2), uv_faces.is_none() ? mesh.F : faces_from(uv_faces, "uv_faces")};
          for (py::ssize_t i = 0; i < d.shape(0); ++i) map->uv.row(i) << d.at(i, 0), d.at(i, 1);
          if (map->F_uv.rows() != mesh.F.rows()) throw InvalidInput("uv_faces: must have one row per face of F");
          if (map->F_uv.size() > 0 && (map->F_uv.minCoeff() < 0 || map->F_uv.maxCoeff() >= map->uv.rows()))
            throw InvalidInput("uv: an index of " + std::string(uv_faces.is_none() ? "F" : "uv_faces") + " is outside the " +
                               std::to_string(map->uv.rows()) + " UV rows");
        }
        io::check_writable_mesh_path(path);
        py::gil_scoped_release nogil;
        io::write_mesh(path, mesh, map ? &*map : nullptr);
      },
      py::arg("path"), py::arg("V"), py::arg("F"), py::arg("uv") = py::none(), py::arg("uv_faces") = py::none(),
      "Writes a mesh atomically in the format of its extension (.obj, .glb, .gltf, .ply); uv (k x 2) with uv_faces "
      "(m x 3, default F) adds per-corner UVs (OBJ vt, glTF TEXCOORD_0, PLY s, t).");

  // ---- maps
  py::class_<PyMap>(m, "Map", "A UV map of a project: the initial one or an assisted one.")
      .def_property_readonly("slot", [](const PyMap& r) { return to_string(r.slot); })
      .def_property_readonly("uv", [](const PyMap& r) { return to_numpy(r.uv().uv); }, "UV per output vertex (k x 2)")
      .def_property_readonly("faces", [](const PyMap& r) { return to_numpy(r.uv().F_uv); },
                             "triangles over the output vertices (m x 3)")
      .def_property_readonly("vmapping", [](const PyMap& r) { return to_numpy(r.vmapping()); },
                             "input vertex of each output vertex, as in xatlas; -1 where vertex insertion added one")
      .def_property_readonly("vertices", [](const PyMap& r) { return to_numpy(r.vertices()); },
                             "3D position of each output vertex (k x 3)")
      .def_property_readonly("face_parent", [](const PyMap& r) { return to_numpy(r.shared->project.input_faces_of_map(r.initial.get())); },
                             "input face of each output face")
      .def_property_readonly("mesh", [](const PyMap& r) { return py::make_tuple(to_numpy(r.initial->mesh.V), to_numpy(r.initial->mesh.F)); },
                             "(V, F) of the mesh the map is on: the repaired input plus inserted vertices")
      .def_property_readonly("metrics", [](const PyMap& r) { return to_python(r.report()); },
                             "the report, with the keys of the CLI's --json")
      .def_property_readonly("cut", [](const PyMap& r) {
        const nlohmann::json j = io::to_json(*r.initial, r.initial->options);
        nlohmann::json c{{"was_cut", r.initial->was_cut}};
        for (const char* k : {"cut_edges", "cut_percent", "cut_nodes", "cut_paths", "augment_iterations", "augment_l2",
                              "augment_coarse_faces", "avoided_cut", "seams_honoured", "seams_refused", "inserted_vertices"})
          if (j.contains(k)) c[k] = j[k];
        return to_python(c);
      }, "the cut report (was_cut, cut_edges, cut_percent, cut_nodes, cut_paths, ...)")
      .def_property_readonly("adjust", [](const PyMap& r) { return r.assisted ? to_python(io::to_json(r.assisted->adjust)) : py::object(py::none()); },
                             "the R_a region report of an assisted map (faces, density_before, density_after, ...)")
      .def_property_readonly("fixed", [](const PyMap& r) { return r.assisted ? to_python(io::to_json(r.assisted->fixed)) : py::object(py::none()); },
                             "the R_f region report of an assisted map")
      .def_property_readonly("warnings", [](const PyMap& r) { return r.assisted ? r.assisted->warnings : r.warnings; })
      .def_property_readonly("project", [](const PyMap& r) { return PyProject{r.shared}; })
      .def("__repr__", [](const PyMap& r) {
        const UvMetrics& mt = r.assisted ? r.assisted->metrics : r.initial->metrics;
        return "<uvbrush.Map " + std::string(to_string(r.slot)) + ": " + std::to_string(r.uv().uv.rows()) + " vertices, " +
               std::to_string(r.uv().F_uv.rows()) + " faces, L2 " + std::to_string(mt.l2_stretch) + ">";
      });

  py::class_<PyRemesh>(m, "Remesh", "A geometry-image remesh; unpacks as (V, F, uv) with uv per corner (m x 3 x 2).")
      .def("__iter__", [](const PyRemesh& g) { return py::iter(g.as_tuple()); })
      .def("__len__", [](const PyRemesh&) { return 3; })
      .def("__getitem__", [](const PyRemesh& g, int i) { return g.as_tuple()[py::int_(i)]; })
      .def_property_readonly("V", [](const PyRemesh& g) { return to_numpy(g.report->remesh.stitched.V); })
      .def_property_readonly("F", [](const PyRemesh& g) { return to_numpy(g.report->remesh.stitched.F); })
      .def_property_readonly("uv", [](const PyRemesh& g) { return corner_uvs(g.report->remesh.stitched_uv); })
      .def_property_readonly("image", [](const PyRemesh& g) {
        const GeometryImage& img = g.report->remesh.image;
        return to_numpy(img.positions).attr("reshape")(img.n, img.n, 3);
      }, "the geometry image, n x n x 3 positions (row j, column i at UV (i, j)/(n-1))")
      .def_property_readonly("normals", [](const PyRemesh& g) {
        const GeometryImage& img = g.report->remesh.image;
        return to_numpy(img.normals).attr("reshape")(img.n, img.n, 3);
      })
      .def_property_readonly("report", [](const PyRemesh& g) { return to_python(io::to_json(*g.report)); },
                             "the CLI's remesh --json report (fit, max_uv_displacement, manifold, hausdorff, ...)");

  py::class_<PyProject>(m, "Project",
                        "One mesh through the pipeline, keeping the cut and solvers between calls (core Project).")
      .def(py::init([](const py::object& V, const py::object& F) { return PyProject{new_shared(mesh_from(V, F))}; }),
           py::arg("V"), py::arg("F"))
      .def_property_readonly("input", [](const PyProject& p) {
        const TriMesh& t = p.shared->project.input();
        return py::make_tuple(to_numpy(t.V), to_numpy(t.F));
      })
      .def_property_readonly("repairs", [](const PyProject& p) { return p.shared->project.prepared().repairs; })
      .def_property_readonly("repair_records", [](const PyProject& p) { return to_python(io::repairs_json(p.shared->project.prepared())); },
                             "the repairs as dicts: kind, count, where (input ids), vertices_added, message")
      .def_property_readonly("parts", [](const PyProject& p) { return p.shared->project.parts(); },
                             "connected parts: map() gives each its own chart, packed into the unit square")
      .def("map", [](const PyProject& p, const py::kwargs& kw) {
        const ParamOptions o = io::param_options_from_json(options_json(kw));
        check_options(o);
        return map_of(p.shared, o);
      }, "The initial map; keyword options as parameterize().")
      .def("assist", [](const PyProject& p, const py::object& adjust, const py::object& fixed, const py::object& groups,
                        const py::kwargs& kw) {
        const AssistOptions o = io::assist_options_from_json(options_json(kw));
        check_options(o);
        RegionSets sets{ids_from(adjust, "adjust"), ids_from(fixed, "fixed")};
        sets.groups = groups_from(groups);
        return assist_of(p.shared, sets, o);
      }, py::arg("adjust") = py::none(), py::arg("fixed") = py::none(), py::arg("groups") = py::none(),
         "Re-parameterizes the initial map: adjust / fixed are input face ids; groups = [{'name', 'faces',\n"
         "'adjust_ratio'}] named parts of R_a with their own target ratio; options as assist().")
      .def("preview", [](const PyProject& p, const py::object& adjust, const py::object& fixed, const py::object& strength) {
        const RegionSets sets{ids_from(adjust, "adjust"), ids_from(fixed, "fixed")};
        const std::optional<double> s = strength.is_none() ? std::nullopt : std::optional<double>(py::cast<double>(strength));
        PyMap r{p.shared, MapSlot::Preview, nullptr, nullptr, {}};
        py::gil_scoped_release nogil;
        std::lock_guard<std::mutex> lock(p.shared->mu);
        r.initial = p.shared->project.initial();
        if (!r.initial) throw InvalidInput("the project has no initial map yet: call map() first");
        r.assisted = s ? p.shared->project.preview(sets, *s) : p.shared->project.preview(sets);
        return r;
      }, py::arg("adjust") = py::none(), py::arg("fixed") = py::none(), py::arg("strength") = py::none(),
         "One spring re-solve (the live preview of a brush stroke); its solver is kept between calls.")
      .def("remesh", [](const PyProject& p, const std::string& slot, const py::kwargs& kw) {
        const MapSlot s = parse_map_slot(slot);
        PyMap r{p.shared, s, p.shared->project.initial(), nullptr, {}};
        if (!r.initial) throw InvalidInput("the project has no initial map yet: call map() first");
        if (s != MapSlot::Initial) {
          r.assisted = p.shared->project.assisted(s);
          if (!r.assisted) throw InvalidInput(std::string("the project has no ") + to_string(s) + " map");
        }
        return remesh_of(r, kw);
      }, py::arg("map") = "initial", "Geometry-image remesh of a slot's map (grid=n, evaluate, samples, seed).")
      .def("grid_support", [](const PyProject& p) { return to_python(io::to_json(p.shared->project.grid_support())); },
           "Which grid sizes the initial map serves (quantum, min_grid, suggested, ...).")
      .def("sharp_faces", [](const PyProject& p, double angle) { return to_numpy(p.shared->project.sharp_faces(angle)); },
           py::arg("angle"), "Input face ids at edges whose normals turn by more than `angle` degrees.")
      .def("sphere_faces", [](const PyProject& p, const std::array<double, 3>& c, double radius) {
        return to_numpy(p.shared->project.sphere_faces(Eigen::Vector3d(c[0], c[1], c[2]), radius));
      }, py::arg("center"), py::arg("radius"), "Input face ids whose centroid lies in the ball.")
      .def("grown_faces", [](const PyProject& p, const py::object& faces, int rings) {
        return to_numpy(p.shared->project.grown_faces(ids_from(faces, "faces"), rings));
      }, py::arg("faces"), py::arg("rings"))
      .def_property_readonly("initial", [](const PyProject& p) -> py::object {
        auto init = p.shared->project.initial();
        if (!init) return py::none();
        return py::cast(PyMap{p.shared, MapSlot::Initial, init, nullptr, p.shared->project.warnings()});
      });

  // ---- one-call functions (each makes a Project)
  m.def("parameterize", [](const py::object& V, const py::object& F, const py::kwargs& kw) {
    const ParamOptions o = io::param_options_from_json(options_json(kw));
    check_options(o);
    return map_of(new_shared(mesh_from(V, F)), o);
  }, py::arg("V"), py::arg("F"),
     "Maps a triangle mesh onto the unit square (or circle) -> Map. Options (the CLI's param flags):\n"
     "domain, method, grid, max_iterations, eta, damping, damping_min_gain, tolerance, polish_steps, start, lu,\n"
     "corner_candidates, insert, augment ('auto'/'on'/'off'), max_augment, augment_rounds.");
  m.def("assist", [](const py::object& V, const py::object& F, const py::object& adjust, const py::object& fixed,
                     const py::object& init, const py::object& param_options, const py::kwargs& kw) {
    const AssistOptions o = io::assist_options_from_json(options_json(kw));
    check_options(o);
    const RegionSets sets{ids_from(adjust, "adjust"), ids_from(fixed, "fixed")};
    if (sets.adjust.empty() && sets.fixed.empty()) throw InvalidInput("selection is empty: give adjust and/or fixed face ids");
    if (init.is_none()) {
      const ParamOptions po = io::param_options_from_json(options_json(param_options));
      check_options(po);
      const PyMap first = map_of(new_shared(mesh_from(V, F)), po);
      return assist_of(first.shared, sets, o);
    }
    if (!param_options.is_none()) throw InvalidOption("param_options: give either init or param_options");
    if (!py::isinstance<PyMap>(init)) throw InvalidInput("init: expected a uvbrush.Map (a result of parameterize or assist)");
    const PyMap& r = py::cast<const PyMap&>(init);
    const TriMesh given = mesh_from(V, F);
    const TriMesh& mine = r.shared->project.input();
    if (given.V.rows() != mine.V.rows() || given.F.rows() != mine.F.rows() || given.V != mine.V || given.F != mine.F)
      throw InvalidInput("init: is a map of another mesh (vertices or faces differ from V, F)");
    return assist_of(r.shared, sets, o, r.initial);
  }, py::arg("V"), py::arg("F"), py::arg("adjust") = py::none(), py::arg("fixed") = py::none(), py::arg("init") = py::none(),
     py::arg("param_options") = py::none(),
     "Re-parameterizes so R_a (adjust face ids) gets more resolution and R_f (fixed) keeps its UVs -> Map.\n"
     "init: a Map of the same V, F (else the initial map is computed with param_options). Options (the\n"
     "CLI's assist flags): solver ('descent'/'spring'), strength, sweeps, direction, seed, spring_eta,\n"
     "spring_iterations.");
  m.def("remesh", [](const PyMap& r, const py::object& n, const py::kwargs& kw) {
    py::kwargs all = kw;
    if (!n.is_none()) {
      if (all.contains("grid")) throw InvalidOption("remesh: give the size as n or as grid, not both");
      all["grid"] = n;
    }
    return remesh_of(r, all);
  }, py::arg("map"), py::arg("n") = py::none(),
     "Geometry-image remesh of a Map at n x n (re-quantised when its boundary was built for another n)\n"
     "-> Remesh, which unpacks as (V2, F2, uv2). Options: evaluate (Metro distances), samples, seed.");
  m.def("hausdorff", [](const py::object& VA, const py::object& FA, const py::object& VB, const py::object& FB,
                        const py::object& samples, const py::object& seed, const py::object& faces_a) {
    const TriMesh A = mesh_from(VA, FA), B = mesh_from(VB, FB);
    HausdorffOptions o;
    try {
      if (!samples.is_none()) o.samples = py::cast<long>(samples);
      if (!seed.is_none()) o.seed = py::cast<std::uint64_t>(seed);
    } catch (const py::cast_error&) {
      throw InvalidOption("hausdorff: samples and seed must be non-negative integers");
    }
    check_options(o);
    o.faces_a = ids_from(faces_a, "faces_a");
    HausdorffResult h;
    {
      py::gil_scoped_release nogil;
      h = hausdorff(A, B, o);
    }
    return to_python(io::to_json(h));
  }, py::arg("VA"), py::arg("FA"), py::arg("VB"), py::arg("FB"), py::arg("samples") = py::none(),
     py::arg("seed") = py::none(), py::arg("faces_a") = py::none(),
     "Metro distances between two meshes -> dict (max, mean, rms, a_to_b_*, b_to_a_*, diag, ...).");
}
