// _lapmesh: core and the request layer on NumPy arrays, for the Python package lapmesh
// (python/lapmesh/, docs/python.md). The Python side checks shapes and dtypes and writes each
// request's fields as the JSON the HTTP API takes, so that every default, range and message comes
// from requests/ as for the CLI and the server; this module checks the mesh again (it must never
// crash the interpreter), runs the work with the GIL released and turns core's errors into the
// package's exceptions (lapmesh/_errors.py).
#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <dlfcn.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdint>
#include <exception>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <utility>
#include <variant>

#include <nlohmann/json.hpp>

#include "cli/cli.h"
#include "lapmesh/error.h"
#include "lapmesh/filters.h"
#include "lapmesh/io/write_mesh.h"
#include "lapmesh/laplacian.h"
#include "lapmesh/mass.h"
#include "lapmesh/operators.h"
#include "lapmesh/spectrum.h"
#include "lapmesh/tuning.h"
#include "requests/fields.h"
#include "requests/json_encode.h"
#include "requests/requests.h"

namespace py = pybind11;
using namespace lapmesh;

namespace {

using RowPositions = py::array_t<double, py::array::c_style>;
using RowTriangles = py::array_t<std::int32_t, py::array::c_style>;

// The mesh the arrays describe, checked: n x 3 finite positions, m >= 1 rows of 3 ids below n.
// The Python side has checked dtypes and shapes already; this is the last line before core.
Mesh mesh_of(const RowPositions& V, const RowTriangles& F) {
  if (V.ndim() != 2 || V.shape(1) != 3) throw InputError("V must be an n x 3 array");
  if (F.ndim() != 2 || F.shape(1) != 3) throw InputError("F must be an m x 3 array");
  if (F.shape(0) < 1) throw InputError("F has no triangle");
  const Eigen::Index n = V.shape(0), m = F.shape(0);
  if (n > std::numeric_limits<int>::max() || m > std::numeric_limits<int>::max())
    throw InputError("the mesh has more vertices or faces than lapmesh handles (2^31 - 1)");
  Mesh mesh;
  mesh.positions =
      Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>>(V.data(), n, 3);
  mesh.triangles =
      Eigen::Map<const Eigen::Matrix<std::int32_t, Eigen::Dynamic, 3, Eigen::RowMajor>>(F.data(), m,
                                                                                        3);
  for (Eigen::Index v = 0; v < n; ++v)
    for (int c = 0; c < 3; ++c)
      if (!std::isfinite(mesh.positions(v, c)))
        throw InputError("V[" + std::to_string(v) + "] has a non-finite coordinate");
  for (Eigen::Index f = 0; f < m; ++f)
    for (int c = 0; c < 3; ++c)
      if (mesh.triangles(f, c) < 0 || mesh.triangles(f, c) >= n)
        throw InputError("F[" + std::to_string(f) + "] names vertex " +
                         std::to_string(mesh.triangles(f, c)) + ", not in [0, " +
                         std::to_string(n) + ")");
  return mesh;
}

// A request's fields as the JSON the Python side wrote.
nlohmann::json fields_json(const std::string& text) {
  try {
    nlohmann::json object = nlohmann::json::parse(text);
    if (!object.is_object()) throw ParameterError("the fields must be a JSON object");
    return object;
  } catch (const nlohmann::json::exception& e) {
    throw ParameterError(std::string("malformed fields: ") + e.what());
  }
}

requests::Limits limits_of(const Mesh& mesh) { return {.vertices = mesh.vertex_count()}; }

// An n x k column-major matrix handed to NumPy without a copy: the array (Fortran order) owns
// the Eigen matrix through a capsule.
template <class Scalar>
py::array fortran_array(Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>&& matrix) {
  using Matrix = Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>;
  auto* owned = new Matrix(std::move(matrix));
  py::capsule owner(owned, [](void* p) { delete static_cast<Matrix*>(p); });
  const auto rows = static_cast<py::ssize_t>(owned->rows());
  const auto cols = static_cast<py::ssize_t>(owned->cols());
  const auto size = static_cast<py::ssize_t>(sizeof(Scalar));
  return py::array_t<Scalar>({rows, cols}, {size, size * rows}, owned->data(), owner);
}

// n x 3 positions as a C-ordered float64 array (rows are points, as V).
py::array_t<double> positions_array(const Eigen::MatrixX3d& positions) {
  py::array_t<double> out({static_cast<py::ssize_t>(positions.rows()), py::ssize_t{3}});
  Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>>(
      out.mutable_data(), positions.rows(), 3) = positions;
  return out;
}

py::array_t<double> vector_array(const Eigen::VectorXd& values) {
  py::array_t<double> out(static_cast<py::ssize_t>(values.size()));
  std::copy(values.data(), values.data() + values.size(), out.mutable_data());
  return out;
}

// A sparse matrix as the (data, indices, indptr) of its CSR form.
py::tuple csr_parts(const Eigen::SparseMatrix<double>& matrix) {
  Eigen::SparseMatrix<double, Eigen::RowMajor, std::int32_t> rows = matrix;
  rows.makeCompressed();
  const auto nnz = static_cast<py::ssize_t>(rows.nonZeros());
  py::array_t<double> data(nnz);
  py::array_t<std::int32_t> indices(nnz), indptr(static_cast<py::ssize_t>(rows.rows()) + 1);
  std::copy(rows.valuePtr(), rows.valuePtr() + nnz, data.mutable_data());
  std::copy(rows.innerIndexPtr(), rows.innerIndexPtr() + nnz, indices.mutable_data());
  std::copy(rows.outerIndexPtr(), rows.outerIndexPtr() + rows.rows() + 1, indptr.mutable_data());
  return py::make_tuple(data, indices, indptr);
}

// OpenBLAS on one thread while lapmesh works, as tune_process() sets it for the CLI and the
// server (lapmesh/tuning.h): the eigensolver splits its dense products itself, and only so are
// its results the CLI's bit for bit (OpenBLAS's own split rounds differently). Restored when the
// last call in flight ends, so NumPy's products keep their threads otherwise. Looked up as
// tune_process looks it up; another BLAS is left alone.
class SingleThreadedBlas {
 public:
  SingleThreadedBlas() {
    std::lock_guard lock(mutex_);
    if (users_++ == 0 && get_ && set_) {
      saved_ = get_();
      if (saved_ != 1) set_(1);
    }
  }
  ~SingleThreadedBlas() {
    std::lock_guard lock(mutex_);
    if (--users_ == 0 && get_ && set_ && saved_ != 1) set_(saved_);
  }
  SingleThreadedBlas(const SingleThreadedBlas&) = delete;
  SingleThreadedBlas& operator=(const SingleThreadedBlas&) = delete;

 private:
  using Get = int (*)();
  using Set = void (*)(int);
  static inline std::mutex mutex_;
  static inline int users_ = 0, saved_ = 1;
  static inline const Get get_ =
      reinterpret_cast<Get>(dlsym(RTLD_DEFAULT, "openblas_get_num_threads"));
  static inline const Set set_ =
      reinterpret_cast<Set>(dlsym(RTLD_DEFAULT, "openblas_set_num_threads"));
};

// Runs `work(cancel, progress)` on a thread of its own while the calling thread waits with the
// GIL released, taking it back every 50 ms to run Python's signal handlers (which run only on the
// main thread, hence not on the worker) and the progress callable with the latest fraction. A
// KeyboardInterrupt (or an exception of the callable) sets `cancel`, which core checks between
// its steps, and is raised once the worker has stopped; work that core cannot stop finishes
// first. Core never calls back into Python, so the worker needs no GIL.
template <class Work>
auto run_released(Work work, const py::object& progress = py::none()) {
  using Result = decltype(work(nullptr, nullptr));
  std::atomic<bool> cancel{false};
  std::atomic<double> fraction{-1.0};
  std::optional<Result> result;
  std::exception_ptr failure;
  std::mutex mutex;
  std::condition_variable finished;
  bool done = false;
  const SingleThreadedBlas blas;
  std::thread worker([&] {
    try {
      result.emplace(work(&cancel, &fraction));
    } catch (...) {
      failure = std::current_exception();
    }
    std::lock_guard lock(mutex);
    done = true;
    finished.notify_all();
  });
  std::optional<py::error_already_set> python_error;
  double reported = -1.0;
  for (;;) {
    bool stopped;
    {
      py::gil_scoped_release release;
      std::unique_lock lock(mutex);
      stopped = finished.wait_for(lock, std::chrono::milliseconds(50), [&] { return done; });
    }
    if (!python_error) {
      if (PyErr_CheckSignals() != 0) {
        python_error.emplace();  // fetches KeyboardInterrupt (or what a handler raised)
        cancel = true;
      } else if (!progress.is_none() && fraction.load() > reported) {
        reported = fraction.load();
        try {
          progress(reported);
        } catch (py::error_already_set& e) {
          python_error.emplace(std::move(e));
          cancel = true;
        }
      }
    }
    if (stopped) break;
  }
  worker.join();
  if (python_error) throw std::move(*python_error);
  if (failure) std::rethrow_exception(failure);
  return std::move(*result);
}

// ---- the functions ------------------------------------------------------------------------------

py::tuple read_arrays(const std::string& path, const std::string& weld_text) {
  const WeldOptions weld = requests::parse_weld(weld_text, "weld");
  cli::LoadedMesh loaded = run_released([&](auto, auto) { return cli::load_mesh(path, weld); });
  const Mesh& mesh = loaded.mesh;
  RowTriangles F({static_cast<py::ssize_t>(mesh.face_count()), py::ssize_t{3}});
  Eigen::Map<Eigen::Matrix<std::int32_t, Eigen::Dynamic, 3, Eigen::RowMajor>>(
      F.mutable_data(), mesh.face_count(), 3) = mesh.triangles;
  return py::make_tuple(positions_array(mesh.positions), F, to_json(loaded.report).dump());
}

void write_arrays(const std::string& path, const RowPositions& V, const RowTriangles& F) {
  const Mesh mesh = mesh_of(V, F);
  run_released([&](auto, auto) {
    write_mesh_file(mesh, path);
    return 0;
  });
}

py::tuple laplacian_csr(const RowPositions& V, const RowTriangles& F, const std::string& kind) {
  const Mesh mesh = mesh_of(V, F);
  const LaplacianKind parsed = parse_laplacian_kind(kind);
  return csr_parts(
      run_released([&](auto, auto) { return laplacian(parsed, mesh.positions, mesh.triangles); }));
}

py::array_t<double> mass_diagonal(const RowPositions& V, const RowTriangles& F,
                                  const std::string& kind) {
  const Mesh mesh = mesh_of(V, F);
  const MassKind parsed = parse_mass_kind(kind);
  return vector_array(vertex_areas(parsed, mesh.positions, mesh.triangles));
}

// The spectrum request {"laplacian", "mass", "k", "basis_precision"}: (eigenvalues, n x k vectors
// in Fortran order, float64 or float32 as basis_precision asks).
py::tuple eigs(const RowPositions& V, const RowTriangles& F, const std::string& fields,
               const py::object& progress) {
  const Mesh mesh = mesh_of(V, F);
  const nlohmann::json body = fields_json(fields);
  requests::JsonFields parsed(body);
  const requests::SpectrumSpec spec = requests::parse_spectrum(parsed, limits_of(mesh));
  Eigenbasis basis = run_released(
      [&](const std::atomic<bool>* cancel, std::atomic<double>* fraction) {
        SpectrumOptions options;
        options.cancel = cancel;
        options.progress = [fraction](double f) { fraction->store(f); };
        return requests::apply_spectrum(spec, mesh, options);
      },
      progress);
  py::array vectors = basis.precision() == BasisPrecision::float32
                          ? fortran_array(std::move(basis.vectors_float32))
                          : fortran_array(std::move(basis.vectors));
  return py::make_tuple(vector_array(basis.eigenvalues), std::move(vectors));
}

// A filter request {"type", ...}: spectral on the given basis (eigenvalues, n x k vectors of the
// request's Laplacian and mass) or on one computed as `lapmesh filter` computes it
// (requests::spectrum_for), or classical smoothing.
// `spectral` says which of the two the caller offers (lapmesh.filter or lapmesh.smooth). The
// vectors come as float64 (`vectors`) or float32 (`vectors_float32`, held as they are).
py::array_t<double> filter(const RowPositions& V, const RowTriangles& F, const std::string& fields,
                           bool spectral, std::optional<Eigen::VectorXd> eigenvalues,
                           std::optional<Eigen::MatrixXd> vectors,
                           std::optional<Eigen::MatrixXf> vectors_float32,
                           const py::object& progress) {
  const Mesh mesh = mesh_of(V, F);
  const nlohmann::json body = fields_json(fields);
  requests::JsonFields parsed(body);
  const requests::FilterSpec parsed_spec = requests::parse_filter(parsed, limits_of(mesh));
  const auto* spec = std::get_if<requests::SpectralFilter>(&parsed_spec);
  if (spectral != (spec != nullptr))
    throw ParameterError(std::string("\"") + requests::type_name(parsed_spec) + "\" is " +
                         (spectral ? "classical smoothing: use lapmesh.smooth"
                                   : "a spectral filter: use lapmesh.filter"));
  if (!spec)
    return positions_array(run_released(
        [&](const std::atomic<bool>* cancel, auto) {
          return requests::apply_smoothing(std::get<requests::Smoothing>(parsed_spec), mesh,
                                           cancel);
        },
        progress));
  Eigenbasis basis;
  const bool given = vectors || vectors_float32;
  if (given) {
    if (vectors) basis.vectors = std::move(*vectors);
    if (vectors_float32) basis.vectors_float32 = std::move(*vectors_float32);
    if (!eigenvalues || basis.vertex_count() != mesh.vertex_count() ||
        basis.vector_count() != eigenvalues->size())
      throw ParameterError("basis must be (eigenvalues of length k, an n x k array of vectors)");
    basis.laplacian = spec->laplacian;
    basis.mass_kind = spec->mass;
    basis.eigenvalues = std::move(*eigenvalues);
    // The mass the basis is orthonormal in (the robust Laplacian's is its own).
    basis.mass =
        laplace_operators(spec->laplacian, spec->mass, mesh.positions, mesh.triangles).mass;
    // Held at the request's basis_precision, as the service holds it.
    basis = with_precision(std::move(basis), spec->basis_precision);
  }
  return positions_array(run_released(
      [&](const std::atomic<bool>* cancel, std::atomic<double>* fraction) {
        if (!given) {
          SpectrumOptions options;
          options.cancel = cancel;
          options.progress = [fraction](double f) { fraction->store(f); };
          basis = requests::apply_spectrum(requests::spectrum_for(*spec), mesh, options);
        }
        return requests::apply_spectral_filter(
            *spec, basis, spectral_coefficients(basis, mesh.positions), mesh.positions);
      },
      progress));
}

py::array_t<std::int32_t> roi(const RowPositions& V, const RowTriangles& F,
                              const std::string& fields) {
  const Mesh mesh = mesh_of(V, F);
  const nlohmann::json body = fields_json(fields);
  requests::JsonFields parsed(body);
  const requests::RoiBall ball = requests::parse_roi(parsed, limits_of(mesh));
  const std::vector<int> ids = requests::apply_roi(ball, mesh);
  py::array_t<std::int32_t> out(static_cast<py::ssize_t>(ids.size()));
  std::copy(ids.begin(), ids.end(), out.mutable_data());
  return out;
}

py::dict outcome_dict(requests::EditOutcome&& outcome) {
  py::dict out;
  out["positions"] = positions_array(outcome.positions);
  out["free_vertices"] = outcome.free_vertices;
  out["iterations"] = outcome.iterations;
  out["converged"] = outcome.converged;
  out["energies"] = outcome.energies;
  return out;
}

// An edit request {"method", ...} solved once, as `lapmesh edit` does.
py::dict edit(const RowPositions& V, const RowTriangles& F, const std::string& fields) {
  const Mesh mesh = mesh_of(V, F);
  const nlohmann::json body = fields_json(fields);
  requests::JsonFields parsed(body);
  const requests::EditSpec spec = requests::parse_edit(parsed, limits_of(mesh));
  return outcome_dict(run_released([&](const std::atomic<bool>* cancel, auto) {
    return requests::apply_edit(spec, mesh, cancel);
  }));
}

// An edit's session (requests::EditSession): the region and its factorisation built once, then a
// solve per set of handle targets; ARAP continues each solve from the previous one (a drag)
// until reset().
class Editor {
 public:
  Editor(const RowPositions& V, const RowTriangles& F, const std::string& fields)
      : mesh_(mesh_of(V, F)) {
    const nlohmann::json body = fields_json(fields);
    requests::JsonFields parsed(body);
    spec_ = requests::parse_edit(parsed, limits_of(mesh_));
    problem_ = requests::edit_problem(spec_, mesh_);
    session_ = run_released([&](auto, auto) {
      return std::make_shared<requests::EditSession>(spec_, mesh_, problem_.region);
    });
  }

  // Targets: one row per handle, in the order of handles(); none: the request's own.
  py::dict solve(const std::optional<Eigen::MatrixX3d>& targets, std::optional<int> iterations) {
    requests::EditSpec spec = spec_;
    if (iterations) {
      if (*iterations < 1)
        throw ParameterError("iterations must be at least 1, got " + std::to_string(*iterations));
      spec.iterations = *iterations;
    }
    const Eigen::MatrixX3d& goal = targets ? *targets : problem_.targets;
    return outcome_dict(run_released([&](const std::atomic<bool>* cancel, auto) {
      std::lock_guard lock(warm_mutex_);
      return session_->solve(spec, goal, cancel, &warm_);
    }));
  }

  void reset() {
    std::lock_guard lock(warm_mutex_);
    warm_ = {};
  }
  std::vector<int> handles() const { return problem_.region.handles; }
  std::vector<int> roi() const { return problem_.region.roi; }
  int free_vertices() const { return session_->free_vertex_count(); }
  std::string method() const { return requests::to_string(spec_.method); }

 private:
  Mesh mesh_;
  requests::EditSpec spec_;
  requests::EditProblem problem_;
  std::shared_ptr<const requests::EditSession> session_;
  std::mutex warm_mutex_;
  ArapWarmStart warm_;
};

// Core's error kinds raised as the package's exception classes (lapmesh/_errors.py).
void register_errors() {
  // Kept for the life of the process: translators may run while the interpreter shuts down.
  static auto* errors = new py::module_(py::module_::import("lapmesh._errors"));
  py::register_exception_translator([](std::exception_ptr p) {
    const auto raise = [](const char* name, const std::exception& e) {
      const std::string message = printable_utf8(e.what());
      PyErr_SetString(errors->attr(name).ptr(), message.c_str());
    };
    try {
      if (p) std::rethrow_exception(p);
    } catch (const InputError& e) {
      raise("InputError", e);
    } catch (const ParameterError& e) {
      raise("ParameterError", e);
    } catch (const SolverError& e) {
      raise("SolverError", e);
    } catch (const IoError& e) {
      raise("IoError", e);
    } catch (const Cancelled& e) {
      raise("Cancelled", e);
    } catch (const Error& e) {
      raise("Error", e);
    }
  });
}

}  // namespace

PYBIND11_MODULE(_lapmesh, m) {
  m.doc() = "lapmesh's core on NumPy arrays; use the package lapmesh (docs/python.md)";
  register_errors();
  // SuiteSparse's allocations with huge-page advice, as in the CLI (lapmesh/tuning.h): it changes
  // only how CHOLMOD allocates, for any user of it in the process, and frees with free() still.
  // OpenBLAS's threads are set per call instead (SingleThreadedBlas), since NumPy shares them.
  tune_process({.single_threaded_blas = false, .huge_page_allocator = true});
  m.def("read", &read_arrays, py::arg("path"), py::arg("weld"));
  m.def("write", &write_arrays, py::arg("path"), py::arg("V"), py::arg("F"));
  m.def("laplacian_csr", &laplacian_csr, py::arg("V"), py::arg("F"), py::arg("kind"));
  m.def("mass_diagonal", &mass_diagonal, py::arg("V"), py::arg("F"), py::arg("kind"));
  m.def("eigs", &eigs, py::arg("V"), py::arg("F"), py::arg("fields"), py::arg("progress"));
  m.def("filter", &filter, py::arg("V"), py::arg("F"), py::arg("fields"), py::arg("spectral"),
        py::arg("eigenvalues"), py::arg("vectors"), py::arg("vectors_float32"),
        py::arg("progress"));
  m.def("roi", &roi, py::arg("V"), py::arg("F"), py::arg("fields"));
  m.def("edit", &edit, py::arg("V"), py::arg("F"), py::arg("fields"));
  m.def("tune_process", [] { tune_process(); });
  py::class_<Editor>(m, "Editor")
      .def(py::init<const RowPositions&, const RowTriangles&, const std::string&>(), py::arg("V"),
           py::arg("F"), py::arg("fields"))
      .def("solve", &Editor::solve, py::arg("targets"), py::arg("iterations"))
      .def("reset", &Editor::reset)
      .def_property_readonly("handles", &Editor::handles)
      .def_property_readonly("roi", &Editor::roi)
      .def_property_readonly("free_vertices", &Editor::free_vertices)
      .def_property_readonly("method", &Editor::method);
}
