#include "server/processing.h"

#include <algorithm>
#include <atomic>
#include <cstdio>
#include <mutex>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "lapmesh/arap.h"
#include "lapmesh/editing.h"
#include "lapmesh/error.h"
#include "lapmesh/filters.h"
#include "server/api_error.h"
#include "server/cache_keys.h"
#include "server/held_bytes.h"
#include "server/net/client_watch.h"
#include "server/store.h"

namespace lapmesh::server {
namespace {

// Runs iterative work under the service's time limit for one request: past it (or once the
// server shuts down) core throws Cancelled, which becomes a 503 that says what to ask for instead;
// the client closing its connection stops the work too.
template <class Work>
auto within_work_limit(Service& service, Work&& work) {
  WorkLimit::Budget budget(service.work_limit());
  const DisconnectWatch watch(budget.flag());
  try {
    return work(budget.flag());
  } catch (const Cancelled&) {
    // Nobody reads this answer: the status is for the log and /metrics (nginx's "client closed").
    if (watch.client_left())
      throw ApiError(api_errors::client_closed,
                     "the client closed the connection before the answer");
    char limit[32];
    std::snprintf(limit, sizeof limit, "%g", service.work_limit().max_seconds());
    throw ApiError(api_errors::over_time_limit,
                   std::string("the request needs more than the ") + limit +
                       " s of computation one request may take (--max-request-seconds), or the "
                       "server is shutting down; ask for fewer iterations");
  }
}

// One drag's warm start (the state its last frame left), cached beside its session; frames of one
// drag are serialised by its mutex. Mutable in a cache that hands out const values.
struct ArapDrag {
  mutable std::mutex mutex;
  mutable ArapWarmStart warm;
};

// An edit's ROI as ascending ids without repeats, with a digest for the session's key.
struct RoiIds {
  std::vector<int> ids;
  std::string digest;
};

RoiIds roi_ids(std::vector<int> ids) {
  if (!std::is_sorted(ids.begin(), ids.end())) std::sort(ids.begin(), ids.end());
  ids.erase(std::unique(ids.begin(), ids.end()), ids.end());
  const std::string_view bytes(reinterpret_cast<const char*>(ids.data()), sizeof(int) * ids.size());
  std::string digest = content_id(bytes);
  return {std::move(ids), std::move(digest)};
}

// The cached ball's entry: its ids and their digest, so a drag frame neither walks the mesh nor
// hashes the ROI again.
struct CachedRoi {
  RoiIds roi;
};

std::shared_ptr<const CachedRoi> cached_roi(Service& service, const std::string& id,
                                            const requests::RoiBall& ball) {
  const std::string key = keys::roi_ball(id, ball);
  if (auto hit = service.cache().get<CachedRoi>(key)) return hit;
  auto roi = std::make_shared<const CachedRoi>(
      CachedRoi{roi_ids(requests::apply_roi(ball, *service.mesh(id)))});
  service.cache().put<CachedRoi>(key, roi, sizeof(int) * roi->roi.ids.size() + key.size());
  return roi;
}

// The weights every ARAP session of the stored mesh reads, cached beside its operators.
std::shared_ptr<const ArapWeights> arap_weights(Service& service, const std::string& id) {
  const std::string key = keys::arap_weights(id);
  if (auto hit = service.cache().get<ArapWeights>(key)) return hit;
  auto weights = std::make_shared<const ArapWeights>(lapmesh::arap_weights(*service.mesh(id)));
  service.cache().put<ArapWeights>(key, weights, sparse_bytes(weights->weights) + key.size());
  return weights;
}

}  // namespace

std::shared_ptr<const std::vector<int>> roi_vertices(Service& service, const std::string& id,
                                                     const requests::RoiBall& ball) {
  auto roi = cached_roi(service, id, ball);
  return {roi, &roi->roi.ids};  // shares the cache entry's ownership
}

requests::Limits request_limits(Service& service, const std::string& id) {
  requests::Limits limits;
  limits.vertices = service.info(id).report.vertices;
  limits.max_k = service.options().max_k;
  return limits;
}

StartShape parse_start(requests::JsonFields& fields, const requests::Limits& limits,
                       const std::string* float32_part) {
  StartShape start;
  start.base = requests::parse_base(fields);
  if (float32_part) {
    if (fields.has("positions") || start.base)
      throw ParameterError(std::string("the start shape is given twice, as the form's "
                                       "\"positions\" part and in its \"request\" (") +
                           (start.base ? "\"base\"" : "\"positions\"") + "): send it once");
    start.positions =
        requests::positions_from_float32(*float32_part, limits, "the form's \"positions\" part");
  } else {
    start.positions = requests::parse_positions(fields, limits);
  }
  if (const auto keep = fields.flag("keep")) start.keep = *keep;
  return start;
}

std::shared_ptr<const Eigen::MatrixX3d> held_result(Service& service, const std::string& id,
                                                    const std::string& base) {
  auto held = service.cache().get<Eigen::MatrixX3d>(keys::result(id, base));
  if (!held)
    throw ApiError(api_errors::base_unavailable,
                   "the result \"" + base +
                       "\" named as \"base\" is not held for this mesh (held results are "
                       "dropped as the server's cache fills): send its positions instead");
  return held;
}

KeptResult keep_result(Service& service, const std::string& id, Eigen::MatrixX3d positions) {
  // In place: a cast expression would be evaluated into a fresh n x 3 matrix first.
  for (double& x : positions.reshaped()) x = static_cast<double>(static_cast<float>(x));
  const std::size_t bytes = sizeof(double) * static_cast<std::size_t>(positions.size());
  KeptResult kept{
      content_id(std::string_view(reinterpret_cast<const char*>(positions.data()), bytes)),
      nullptr};
  const std::string key = keys::result(id, kept.id);
  kept.positions = service.cache().get<Eigen::MatrixX3d>(key);
  if (!kept.positions) {
    kept.positions = std::make_shared<const Eigen::MatrixX3d>(std::move(positions));
    service.cache().put<Eigen::MatrixX3d>(key, kept.positions, bytes + key.size());
  }
  return kept;
}

FilterRequest parse_filter_request(const nlohmann::json& body, const requests::Limits& limits,
                                   const std::string* float32_part) {
  requests::JsonFields fields(body);
  fields.also_takes({"positions", "base", "keep", "encoding"});
  FilterRequest request;
  request.spec = requests::parse_filter(fields, limits);
  request.start = parse_start(fields, limits, float32_part);
  request.encoding = requests::parse_positions_encoding(fields);
  return request;
}

Eigen::MatrixX3d filter_positions(Service& service, const std::string& id,
                                  const FilterRequest& request) {
  const requests::FilterSpec& spec = request.spec;
  auto mesh = service.mesh(id);
  const auto held = request.start.base ? held_result(service, id, *request.start.base) : nullptr;
  const Eigen::MatrixX3d* given = held                      ? held.get()
                                  : request.start.positions ? &*request.start.positions
                                                            : nullptr;
  const Eigen::MatrixX3d& start = given ? *given : mesh->positions;
  const auto* spectral = std::get_if<requests::SpectralFilter>(&spec);
  if (!spectral)
    return within_work_limit(service, [&](const std::atomic<bool>* cancel) {
      const auto& smoothing = std::get<requests::Smoothing>(spec);
      if (!given) return requests::apply_smoothing(smoothing, *mesh, cancel);
      Mesh moved = *mesh;
      moved.positions = start;
      return requests::apply_smoothing(smoothing, moved, cancel);
    });
  const std::string type = requests::type_name(spec);
  auto spectrum =
      service.spectrum(id, spectral->laplacian, spectral->mass, spectral->basis_precision);
  const std::string spectra_url = "/api/meshes/" + id + "/spectra";
  if (!spectrum)
    throw ApiError(
        api_errors::spectrum_required,
        "a " + type + " filter needs the " + operator_name(spectral->laplacian, spectral->mass) +
            " spectrum" + requests::precision_note(spectral->basis_precision) +
            " of this mesh: POST " + spectra_url + " first, then retry when its job is done");
  try {
    if (!given)
      return requests::apply_spectral_filter(*spectral, spectrum->basis, spectrum->coefficients,
                                             mesh->positions);
    return requests::apply_spectral_filter(*spectral, spectrum->basis,
                                           spectral_coefficients(spectrum->basis, start), start);
  } catch (const requests::TooFewPairs& e) {  // a larger spectrum can be computed: state, not input
    throw ApiError(api_errors::spectrum_required,
                   "a " + type + " filter needs " + std::to_string(e.needed) + " eigenpairs but " +
                       std::to_string(e.available) + " are computed: POST " + spectra_url +
                       " with a larger k");
  }
}

EditRequest parse_edit_request(const nlohmann::json& body, const requests::Limits& limits,
                               const std::string* float32_part) {
  requests::JsonFields fields(body);
  fields.also_takes({"answer", "drag", "positions", "base", "keep", "encoding"});
  EditRequest request;
  request.spec = requests::parse_edit(fields, limits);
  request.start = parse_start(fields, limits, float32_part);
  if (request.start.positions) {
    const Eigen::MatrixX3d& p = *request.start.positions;
    request.positions_digest =
        content_id(std::string_view(reinterpret_cast<const char*>(p.data()),
                                    sizeof(double) * static_cast<std::size_t>(p.size())));
  }
  request.roi_answer = requests::choice(fields, "answer", "all", {"all", "roi"}, "an edit") == 1;
  request.encoding = requests::parse_positions_encoding(fields);
  if (request.roi_answer && request.encoding != requests::PositionsEncoding::float32)
    throw ParameterError(fields.label("encoding") +
                         " other than \"float32\" is for whole-mesh answers; \"answer\": \"roi\" "
                         "answers float32 rows");
  if (const auto drag = fields.text("drag")) {
    if (drag->empty() || drag->size() > 64 ||
        !std::all_of(drag->begin(), drag->end(), [](char c) { return c >= 0x20 && c <= 0x7e; }))
      throw ParameterError(fields.label("drag") +
                           " must be a string of 1 to 64 printable ASCII characters");
    request.drag = *drag;
  }
  return request;
}

EditResult edit_positions(Service& service, const std::string& id, const EditRequest& request) {
  const requests::EditSpec& spec = request.spec;
  const std::shared_ptr<const Mesh> stored = service.mesh(id);
  const StartShape& start = request.start;
  const auto held = start.base ? held_result(service, id, *start.base) : nullptr;
  const Eigen::MatrixX3d* given = held ? held.get() : start.positions ? &*start.positions : nullptr;
  // A held result's id is the digest of its positions, as positions_digest is of those sent.
  const std::string& digest = start.base ? *start.base : request.positions_digest;
  // The mesh with the start positions, made only when something reads its geometry (the stretch's
  // extents, a new session): a drag's frames on a cached session copy nothing.
  std::shared_ptr<const Mesh> moved;
  const auto rest = [&]() -> const Mesh& {
    if (!given) return *stored;
    if (!moved) {
      auto copy = std::make_shared<Mesh>(*stored);
      copy->positions = *given;
      moved = std::move(copy);
    }
    return *moved;
  };
  // Without the stretch the problem reads ids and targets only.
  const auto problem_mesh = [&]() -> const Mesh& {
    return spec.method == requests::EditMethod::stretch ? rest() : *stored;
  };
  std::shared_ptr<const CachedRoi> ball;
  requests::EditProblem problem;
  // The handles' regions are balls of the stored mesh as /roi finds them (cached, one per ball:
  // the same vertices the page tints), their targets from the start shape.
  const requests::FindBall find_ball = [&](const requests::RoiBall& b) {
    return cached_roi(service, id, b)->roi.ids;
  };
  if (spec.roi_ball) {
    ball = cached_roi(service, id, *spec.roi_ball);
    requests::EditSpec with_ids = spec;
    with_ids.roi_ball.reset();
    with_ids.roi = ball->roi.ids;
    problem = requests::edit_problem(with_ids, problem_mesh(), given, find_ball);
  } else {
    problem = requests::edit_problem(spec, problem_mesh(), given, find_ball);
  }
  EditRegion& region = problem.region;
  const Eigen::MatrixX3d& targets = problem.targets;
  const RoiIds roi = ball ? ball->roi : roi_ids(region.roi);
  EditResult result;
  result.roi = roi.ids;
  const bool arap = spec.method == requests::EditMethod::arap;
  // Another rest shape is another system: its digest joins the ROI's in the key.
  const std::string key = keys::edit_session(id, arap ? "arap" : to_string(spec.laplacian),
                                             given ? roi.digest + "/" + digest : roi.digest,
                                             region.anchors, region.handles);
  auto session = service.cache().get<requests::EditSession>(key);
  result.reused_factorization = session != nullptr;
  if (!session) {
    // On the stored positions a session reads the mesh's cached operator or ARAP weights, built
    // once for all its sessions: a small ROI's session then costs what the ROI reads.
    requests::EditShared shared;
    std::shared_ptr<const Operators> operators;
    std::shared_ptr<const ArapWeights> weights;
    if (!given) {
      if (arap)
        shared.arap = (weights = arap_weights(service, id)).get();
      else
        shared.operators =
            (operators = service.operators(id, spec.laplacian, MassKind::voronoi)).get();
    }
    session = std::make_shared<const requests::EditSession>(spec, rest(), region, shared);
    // Charged what it holds, measured: an estimate from its free vertices alone (576 bytes
    // each) missed its copies sized by the whole mesh, and 325 one-vertex edits of a 134k mesh
    // held 1.5 GB under a 64 MB budget.
    service.cache().put<requests::EditSession>(key, session, session->memory_bytes() + key.size());
  }
  // A session's first solve adds what it keeps for the next (solve workspaces, ARAP's own
  // state), charged once it is known.
  const auto recharge = [&] {
    if (!result.reused_factorization)
      service.cache().recharge(key, session, session->memory_bytes() + key.size());
  };
  if (!arap || !request.drag) {
    result.positions = within_work_limit(service, [&](const std::atomic<bool>* cancel) {
      return session->solve(spec, targets, cancel).positions;
    });
    recharge();
    return result;
  }
  // An ARAP drag's state lives in the cache under the session's key (so a deleted mesh takes it
  // along); evicted, the next frame starts from rest again.
  const std::string drag_key = keys::drag(key, *request.drag);
  auto state = service.cache().get<ArapDrag>(drag_key);
  if (!state) {
    state = std::make_shared<const ArapDrag>();
    const std::size_t cells = session->free_vertex_count() + result.roi.size();
    service.cache().put<ArapDrag>(drag_key, state,
                                  sizeof(Eigen::Matrix3d) * cells + 3 * sizeof(double) * cells);
  }
  std::unique_lock lock(state->mutex, std::try_to_lock);
  if (!lock.owns_lock()) {
    // Frames of one drag run one at a time; one waiting for the frame before it holds no work
    // slot, so a drag's frames sent at once cannot take every slot while they wait.
    const WorkSlotYield yield;
    lock.lock();
  }
  result.positions = within_work_limit(service, [&](const std::atomic<bool>* cancel) {
    return session->solve(spec, targets, cancel, &state->warm).positions;
  });
  recharge();
  return result;
}

}  // namespace lapmesh::server
