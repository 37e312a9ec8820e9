#include "server/processing.h"

#include <algorithm>
#include <atomic>
#include <cstdio>
#include <mutex>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "lapmesh/arap.h"
#include "lapmesh/editing.h"
#include "lapmesh/error.h"
#include "lapmesh/filters.h"
#include "lapmesh/smoothing.h"
#include "server/api_error.h"
#include "server/request_fields.h"
#include "server/store.h"

namespace lapmesh::server {
namespace {

using nlohmann::json;

// What each filter type takes besides "type". Any other field is a 422 that lists these, so a
// misspelt or misplaced parameter (say "lambda" for the implicit time step "t") is never ignored.
struct FilterType {
  std::string name;
  bool smoothing;  // classical smoothing (the options of `lapmesh filter --smooth`), no spectrum
  std::set<std::string> fields;
};

const std::vector<FilterType>& filter_types() {
  static const std::vector<FilterType> types = {
      {"lowpass", false, {"laplacian", "mass", "k"}},
      {"bandreject", false, {"laplacian", "mass", "frequencies"}},
      {"transfer", false, {"laplacian", "mass", "gains"}},
      {"heat", false, {"laplacian", "mass", "t"}},
      {"laplacian_explicit", true, {"weights", "iterations", "lambda"}},
      {"laplacian_implicit", true, {"weights", "iterations", "t", "mass"}},
      {"taubin", true, {"weights", "iterations", "lambda", "mu"}},
  };
  return types;
}

// The request's filter type, with its fields checked against what that type takes.
const FilterType& checked_filter_type(const json& body) {
  const std::string name = string_field(body, "type", "");
  const auto& types = filter_types();
  const auto type =
      std::find_if(types.begin(), types.end(), [&](const FilterType& t) { return t.name == name; });
  if (type == types.end()) {
    std::string names;
    for (const FilterType& t : types) names += (names.empty() ? "" : ", ") + t.name;
    throw ApiError(422, "invalid_parameter",
                   "\"type\" must be one of " + names + "; got \"" + name + "\"");
  }
  for (const auto& [key, value] : body.items()) {
    if (key == "type" || type->fields.count(key)) continue;
    std::string fields;
    for (const std::string& field : type->fields)
      fields += (fields.empty() ? "\"" : ", \"") + field + "\"";
    throw ApiError(422, "invalid_parameter",
                   "unknown field \"" + key + "\" for a " + name + " filter (it takes " + fields + ")");
  }
  return *type;
}

// Runs iterative work under the service's time limit for one request: past it (or once the
// server shuts down) core throws Cancelled, which becomes a 503 that says what to ask for instead.
template <class Work>
auto within_work_limit(Service& service, Work&& work) {
  WorkLimit::Budget budget(service.work_limit());
  try {
    return work(budget.flag());
  } catch (const Cancelled&) {
    char limit[32];
    std::snprintf(limit, sizeof limit, "%g", service.work_limit().max_seconds());
    throw ApiError(503, "over_time_limit",
                   std::string("the request needs more than the ") + limit +
                       " s of computation one request may take (--max-request-seconds), or the "
                       "server is shutting down; ask for fewer iterations");
  }
}

// Classical smoothing with the CLI's names and defaults (server/cmd_filter.cpp), but 10
// iterations unless told.
Eigen::MatrixX3d smoothed_positions(const Mesh& mesh, const std::string& type, const json& body,
                                    const std::atomic<bool>* cancel) {
  const SmoothingWeights weights =
      parse_smoothing_weights(string_field(body, "weights", "uniform"));
  const int iterations = int_field(body, "iterations").value_or(10);
  if (type == "laplacian_implicit") {
    const double t = number_field(body, "t").value_or(default_implicit_time_step(mesh, weights));
    return implicit_smoothing(mesh, weights, t, iterations,
                              mass_kind(string_field(body, "mass", "voronoi")), cancel);
  }
  const double lambda = number_field(body, "lambda").value_or(0.5);
  if (type == "taubin")
    return taubin_smoothing(mesh, weights, lambda, number_field(body, "mu").value_or(-0.53),
                            iterations, cancel);
  return explicit_smoothing(mesh, weights, lambda, iterations, cancel);
}

template <class T>
T required(const std::optional<T>& value, const std::string& type, const char* name) {
  if (!value)
    throw ApiError(422, "invalid_parameter",
                   "a \"" + type + "\" filter needs \"" + name + "\"");
  return *value;
}

}  // namespace

Eigen::MatrixX3d filter_positions(Service& service, const std::string& id, const json& body) {
  const FilterType& filter = checked_filter_type(body);
  const std::string& type = filter.name;
  auto mesh = service.mesh(id);
  if (filter.smoothing)
    return within_work_limit(service, [&](const std::atomic<bool>* cancel) {
      return smoothed_positions(*mesh, type, body, cancel);
    });

  const LaplacianKind laplacian = laplacian_kind(string_field(body, "laplacian", "cotan"));
  const MassKind mass = mass_kind(string_field(body, "mass", "voronoi"));
  auto spectrum = service.spectrum(id, laplacian, mass);
  const std::string spectra_url = "/api/meshes/" + id + "/spectra";
  if (!spectrum)
    throw ApiError(409, "spectrum_required",
                   "a " + type + " filter needs the " + operator_name(laplacian, mass) +
                       " spectrum of this mesh: POST " + spectra_url +
                       " first, then retry when its job is done");
  const Eigenbasis& basis = spectrum->basis;
  if (type == "lowpass") {
    const int keep = required(int_field(body, "k"), type, "k");
    if (keep > basis.size())
      throw ApiError(409, "spectrum_required",
                     "lowpass k = " + std::to_string(keep) + " needs " + std::to_string(keep) +
                         " eigenpairs but " + std::to_string(basis.size()) +
                         " are computed: POST " + spectra_url + " with a larger k");
    if (keep < 1) throw ApiError(422, "invalid_parameter", "lowpass k must be at least 1");
    return lowpass_filter(basis, spectrum->coefficients, keep);
  }
  Eigen::VectorXd gains;
  if (type == "bandreject") {
    gains = bandreject_gains(basis.size(), required(int_array_field(body, "frequencies"), type, "frequencies"));
  } else if (type == "transfer") {
    const std::vector<double> given = required(number_array_field(body, "gains"), type, "gains");
    if (static_cast<int>(given.size()) > basis.size())
      throw ApiError(422, "invalid_parameter",
                     std::to_string(given.size()) + " gains given but the spectrum has " +
                         std::to_string(basis.size()) + " eigenvalues");
    gains = Eigen::Map<const Eigen::VectorXd>(given.data(), static_cast<Eigen::Index>(given.size()));
  } else {
    gains = heat_gains(basis.eigenvalues, required(number_field(body, "t"), type, "t"));
  }
  return transfer_filter(basis, mesh->positions, spectrum->coefficients, gains);
}

namespace {

// {"center": v, "radius": r}: the vertices within r of v along edges, ascending.
std::vector<int> roi_ball(const Mesh& mesh, const json& ball, const char* what) {
  reject_unknown_fields(ball, {"center", "radius"});
  const auto center = int_field(ball, "center");
  const auto radius = number_field(ball, "radius");
  if (!center || !radius)
    throw ApiError(422, "invalid_parameter", std::string(what) + " needs \"center\" and \"radius\"");
  return vertices_within_distance(mesh, *center, *radius);
}

// The ROI as a list of ids or {"center": v, "radius": r} (distance along edges).
std::vector<int> roi_field(const Mesh& mesh, const json& body) {
  if (!body.contains("roi")) throw ApiError(422, "invalid_parameter", "an edit needs \"roi\"");
  const json& roi = body["roi"];
  if (roi.is_object()) return roi_ball(mesh, roi, "\"roi\" as an object");
  return *int_array_field(body, "roi");
}

struct Handles {
  std::vector<int> vertices;
  Eigen::MatrixX3d targets;
};

Handles handles_field(const json& body) {
  if (!body.contains("handles") || !body["handles"].is_array())
    throw ApiError(422, "invalid_parameter",
                   "an edit needs \"handles\": [{\"vertex\": i, \"position\": [x, y, z]}, ...]");
  const json& items = body["handles"];
  Handles handles;
  handles.targets.resize(static_cast<Eigen::Index>(items.size()), 3);
  for (std::size_t i = 0; i < items.size(); ++i) {
    const json& item = items[i];
    if (!item.is_object()) throw ApiError(422, "invalid_parameter", "each handle must be an object");
    reject_unknown_fields(item, {"vertex", "position"});
    const auto vertex = int_field(item, "vertex");
    const auto position = number_array_field(item, "position");
    if (!vertex || !position || position->size() != 3)
      throw ApiError(422, "invalid_parameter",
                     "each handle needs \"vertex\" (an id) and \"position\" ([x, y, z])");
    handles.vertices.push_back(*vertex);
    for (int c = 0; c < 3; ++c) handles.targets(static_cast<Eigen::Index>(i), c) = (*position)[c];
  }
  return handles;
}

struct ArapSession {
  ArapEditor editor;
};

// One drag's warm start (the state its last frame left), cached beside its session; frames of one
// drag are serialised by its mutex. Mutable in a cache that hands out const values.
struct ArapDrag {
  mutable std::mutex mutex;
  mutable ArapWarmStart warm;
};

// "drag": a client's name for one drag, up to 64 printable ASCII characters.
std::optional<std::string> drag_field(const json& body) {
  if (!body.contains("drag")) return std::nullopt;
  const json& value = body["drag"];
  const std::string* name = value.is_string() ? &value.get_ref<const std::string&>() : nullptr;
  if (!name || name->empty() || name->size() > 64 ||
      !std::all_of(name->begin(), name->end(), [](char c) { return c >= 0x20 && c <= 0x7e; }))
    throw ApiError(422, "invalid_parameter",
                   "\"drag\" must be a string of 1 to 64 printable ASCII characters");
  return *name;
}

// "answer": "all" (every vertex, the default) or "roi" (only the ROI's rows).
bool roi_answer_field(const json& body) {
  const std::string answer = string_field(body, "answer", "all");
  if (answer != "all" && answer != "roi")
    throw ApiError(422, "invalid_parameter", "\"answer\" must be all or roi, got \"" + answer + "\"");
  return answer == "roi";
}

int axis_field(const json& body) {
  const std::string axis = string_field(body, "axis", "y");
  if (axis == "x") return 0;
  if (axis == "y") return 1;
  if (axis == "z") return 2;
  throw ApiError(422, "invalid_parameter", "\"axis\" must be x, y or z, got \"" + axis + "\"");
}

// The key names the session by what its factorisation depends on, hashed to stay short.
std::string editor_key(const std::string& id, const std::string& solver, const EditRegion& region) {
  std::vector<int> roi = region.roi, anchors = region.anchors;
  std::sort(roi.begin(), roi.end());
  roi.erase(std::unique(roi.begin(), roi.end()), roi.end());
  std::sort(anchors.begin(), anchors.end());
  const json description = {{"roi", roi}, {"anchors", anchors}, {"handles", region.handles}};
  return "edit/" + id + "/" + solver + "/" + content_id(description.dump());
}

}  // namespace

EditResult edit_positions(Service& service, const std::string& id, const json& body) {
  reject_unknown_fields(body, {"method", "laplacian", "roi", "anchors", "handles", "axis", "rate",
                               "iterations", "answer", "drag"});
  const std::string method = string_field(body, "method", "laplacian");
  const bool roi_answer = roi_answer_field(body);
  const std::optional<std::string> drag = drag_field(body);
  const LaplacianKind laplacian = laplacian_kind(string_field(body, "laplacian", "cotan"));
  auto mesh = service.mesh(id);
  EditRegion region;
  Eigen::MatrixX3d targets;
  if (method == "stretch") {
    StretchSetup setup = stretch_setup(*mesh, axis_field(body), number_field(body, "rate").value_or(0.3));
    region = std::move(setup.region);
    targets = setup.handle_targets;
  } else if (method == "laplacian" || method == "arap") {
    region.roi = roi_field(*mesh, body);
    region.anchors = int_array_field(body, "anchors").value_or(std::vector<int>{});
    Handles handles = handles_field(body);
    region.handles = std::move(handles.vertices);
    targets = std::move(handles.targets);
  } else {
    throw ApiError(422, "invalid_parameter",
                   "\"method\" must be laplacian, arap or stretch; got \"" + method + "\"");
  }
  EditResult result;
  result.roi_answer = roi_answer;
  result.roi = region.roi;
  std::sort(result.roi.begin(), result.roi.end());
  result.roi.erase(std::unique(result.roi.begin(), result.roi.end()), result.roi.end());
  // An estimate: the Cholesky factor of a mesh Laplacian holds a few dozen entries per row.
  auto factor_bytes = [](int free_vertices) { return std::size_t{48} * 12 * (free_vertices + 1); };
  if (method == "arap") {
    ArapOptions options;
    options.max_iterations = int_field(body, "iterations").value_or(options.max_iterations);
    const std::string key = editor_key(id, "arap", region);
    auto session = service.cache().get<ArapSession>(key);
    result.reused_factorization = session != nullptr;
    if (!session) {
      session = std::make_shared<const ArapSession>(ArapSession{ArapEditor(*mesh, region)});
      service.cache().put<ArapSession>(key, session, factor_bytes(session->editor.free_vertex_count()));
    }
    if (!drag) {
      result.positions = within_work_limit(service, [&](const std::atomic<bool>* cancel) {
        options.cancel = cancel;
        return session->editor.solve(targets, options, nullptr).positions;
      });
      return result;
    }
    // The drag's state lives in the cache under the session's key (so a deleted mesh takes it
    // along); evicted, the next frame starts from rest again.
    const std::string drag_key = key + "/drag/" + content_id(*drag);
    auto state = service.cache().get<ArapDrag>(drag_key);
    if (!state) {
      state = std::make_shared<const ArapDrag>();
      const std::size_t cells = session->editor.free_vertex_count() + result.roi.size();
      service.cache().put<ArapDrag>(drag_key, state, sizeof(Eigen::Matrix3d) * cells +
                                                         3 * sizeof(double) * cells);
    }
    std::lock_guard lock(state->mutex);
    result.positions = within_work_limit(service, [&](const std::atomic<bool>* cancel) {
      options.cancel = cancel;
      return session->editor.solve(targets, options, &state->warm).positions;
    });
    return result;
  }
  const std::string key = editor_key(id, to_string(laplacian), region);
  auto editor = service.cache().get<LaplacianEditor>(key);
  result.reused_factorization = editor != nullptr;
  if (!editor) {
    editor = std::make_shared<const LaplacianEditor>(*mesh, laplacian, region);
    service.cache().put<LaplacianEditor>(key, editor, factor_bytes(editor->free_vertex_count()));
  }
  result.positions = editor->solve(targets);
  return result;
}

std::vector<int> roi_vertices(Service& service, const std::string& id, const json& body) {
  auto mesh = service.mesh(id);
  return roi_ball(*mesh, body, "an ROI request");
}

}  // namespace lapmesh::server
