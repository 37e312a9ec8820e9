#include "server/service.h"

#include <sys/stat.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <optional>
#include <stdexcept>
#include <tuple>

#include "lapmesh/clean.h"
#include "lapmesh/error.h"
#include "lapmesh/filters.h"
#include "lapmesh/io/basis_file.h"
#include "lapmesh/io/read_mesh.h"
#include "lapmesh/mesh_hash.h"
#include "requests/json_encode.h"
#include "requests/requests.h"
#include "server/api_error.h"
#include "server/cache_keys.h"
#include "server/held_bytes.h"
#include "server/net/client_watch.h"

namespace lapmesh::server {
namespace {

[[noreturn]] void no_mesh(const std::string& id) {
  throw ApiError(api_errors::not_found, "no mesh with id '" + id + "'");
}

// A job whose mesh was deleted while it ran (by this server, whose DELETE cancels the mesh's
// jobs, or by another on the data dir, which cannot): it fails, and nothing is stored for it.
// Ending `done` with a result URL that is a 404 told the client the work had succeeded.
[[noreturn]] void mesh_deleted_during_job(const std::string& id) {
  throw std::runtime_error("the mesh " + id + " was deleted while the job ran; nothing was stored");
}

// The pairs of the basis file at `path` if it is one of the mesh with this content hash, else 0.
int stored_pairs(const std::filesystem::path& path, std::uint64_t mesh_hash) {
  if (file_stamp(path).size < 0) return 0;
  try {
    std::uint64_t saved_hash = 0;
    const Eigenbasis basis = read_basis_path(path.string(), &saved_hash);
    return saved_hash == mesh_hash ? basis.size() : 0;
  } catch (const std::exception&) {
    return 0;  // unreadable: replaced
  }
}

}  // namespace

std::size_t spectrum_job_bytes(int vertices, int faces, int k, LaplacianKind laplacian) {
  const std::size_t assembly = laplacian == LaplacianKind::robust
                                   ? kRobustBytesPerFace * static_cast<std::size_t>(faces)
                                   : 0;
  const auto n = static_cast<std::size_t>(vertices);
  if (vertices <= 1000)
    return std::max(assembly, sizeof(double) * n * (4 * n + 2 * static_cast<std::size_t>(k)));
  const double pairs = k;
  const KrylovShape shape = krylov_shape(k, 0, vertices);  // the solver's own
  const auto block = static_cast<double>(shape.block);
  const auto basis = static_cast<double>(shape.basis);
  // Columns of n doubles at the job's peak, which comes at one of its last publishes of the
  // partial spectrum or at its end.
  // - The locked pairs and the partial spectrum: at the end, all k + 2b locked (room for a
  //   cluster) beside the last copy published (under k pairs): 2k + 2b. At a publish, the p pairs
  //   locked, the fresh copy of them, and the copy published before (p' pairs), which is held
  //   until the new one replaces it: 2p + p', with p < k and p' at least one group fewer, a group
  //   being about a quarter of the basis: at most about 3k - m/4. A float32 job is counted alike:
  //   its copy is made in doubles and cast, and the doubles are held beside their cast and the
  //   previous float32 copy.
  // - The Krylov basis (m + b; the restart forms its product in place), two blocks (2b) and the
  //   solves' work arrays (b, split over the threads).
  // - 69 for L (7 non-zeros a vertex, 12 bytes each: 10.5), M's vectors and the factor at about
  //   38 non-zeros a vertex (12 bytes each). The factor's fill depends on the mesh's shape, not on
  //   its size (AMD: 26-54 non-zeros a vertex from 3k to 2.2M vertices, docs/http-api.md#memory);
  //   a mesh of higher fill is covered by the slack of the bound on the partial copies, which the
  //   measured jobs at k = 100 stayed under by about 35 columns or more.
  // Checked against the service's measured peaks from 3k to 2.2M vertices
  // (docs/http-api.md#memory).
  const double partial = std::max(2 * pairs + 2 * block, 3 * pairs - basis / 4);
  const double columns = partial + (basis + block) + 2 * block + block + 69;
  const auto solve = static_cast<std::size_t>(sizeof(double) * static_cast<double>(n) * columns);
  return std::max(assembly, kJobFixedBytes + solve);
}

FileStamp file_stamp(const std::filesystem::path& path) {
  struct stat status {};
  if (::stat(path.c_str(), &status) != 0) return {};
  return {std::int64_t{status.st_mtim.tv_sec} * 1'000'000'000 + status.st_mtim.tv_nsec,
          static_cast<std::int64_t>(status.st_size)};
}

std::string operator_name(LaplacianKind laplacian, MassKind mass) {
  if (laplacian == LaplacianKind::graph) return "graph";
  return std::string(to_string(laplacian)) + "." + to_string(mass_kind_used(laplacian, mass));
}

std::string spectrum_name(LaplacianKind laplacian, MassKind mass, BasisPrecision precision) {
  return (precision == BasisPrecision::float32 ? "float32." : "") + operator_name(laplacian, mass);
}

Service::Service(ServiceOptions options)
    : options_(std::move(options)),
      store_(options_.data_dir, options_.max_index_bytes),
      cache_(options_.cache_bytes),
      work_limit_(options_.max_request_seconds),
      memory_(options_.job_memory_bytes),
      body_memory_(body_memory_limit(options_.max_upload_bytes)),
      jobs_(options_.workers, options_.max_queued_jobs) {}

StoredMesh Service::info(const std::string& id) const {
  if (!is_valid_id(id)) no_mesh(id);
  auto stored = store_.find(id);
  if (!stored) no_mesh(id);
  return *stored;
}

void Service::remove(const std::string& id) {
  if (!is_valid_id(id) || !store_.remove(id)) no_mesh(id);
  jobs_.cancel_prefix(keys::jobs_prefix(id));
  for (const std::string& prefix : keys::prefixes_of(id)) cache_.erase_prefix(prefix);
}

std::shared_ptr<const Mesh> Service::mesh(const std::string& id) {
  const StoredMesh stored = info(id);
  const std::string key = keys::mesh(id);
  if (auto cached = cache_.get<Mesh>(key)) return cached;
  const std::optional<std::string> bytes = store_.read_bytes(id);
  if (!bytes) no_mesh(id);  // deleted since info()
  // The id is the bytes' hash and they were validated on upload: anything else means the data dir
  // was damaged or tampered with. That is the server's problem, and the file must not be served.
  std::shared_ptr<const Mesh> cleaned;
  std::string damage;
  if (mesh_id(*bytes, stored.weld) != id) {
    damage = "its bytes do not match their content hash";
  } else {
    try {
      cleaned = std::make_shared<const Mesh>(
          clean_mesh(read_mesh(*bytes, "stored." + stored.format), nullptr,
                     requests::parse_weld(stored.weld, "weld")));
    } catch (const Error& e) {  // unreadable bytes, or a sidecar's weld no upload could give
      damage = printable_utf8(e.what());
    }
  }
  if (!cleaned) {
    store_.quarantine(id);
    std::fprintf(stderr,
                 "lapmesh serve: stored mesh %s is damaged (%s); moved to meshes/%s.corrupt\n",
                 id.c_str(), damage.c_str(), id.c_str());
    throw ApiError(
        api_errors::storage_error,
        "the stored mesh " + id + " is damaged and was taken out of the store; upload it again");
  }
  cache_.put<Mesh>(key, cleaned, mesh_bytes(*cleaned));
  return cleaned;
}

std::shared_ptr<const Operators> Service::operators(const std::string& id, LaplacianKind laplacian,
                                                    MassKind mass) {
  const std::string key = keys::operators(id, laplacian, mass);
  if (auto cached = cache_.get<Operators>(key)) return cached;
  auto shape = mesh(id);
  auto ops = std::make_shared<Operators>(
      laplace_operators(laplacian, mass, shape->positions, shape->triangles));
  cache_.put<Operators>(key, ops, sparse_bytes(ops->laplacian) + sizeof(double) * ops->mass.size());
  return ops;
}

std::shared_ptr<const Spectrum> Service::spectrum(const std::string& id, LaplacianKind laplacian,
                                                  MassKind mass, BasisPrecision precision) {
  auto complete = complete_spectrum(id, laplacian, mass, precision);
  auto partial = partial_spectrum(keys::partial_spectrum(id, laplacian, mass, precision));
  if (partial && (!complete || partial->basis.size() > complete->basis.size())) return partial;
  return complete;
}

std::shared_ptr<const Spectrum> Service::partial_spectrum(const std::string& key) const {
  std::lock_guard lock(partial_mutex_);
  auto it = partial_.find(key);
  return it == partial_.end() ? nullptr : it->second.spectrum;
}

void Service::publish_partial(const std::string& key, const JobControl& owner,
                              std::shared_ptr<const Spectrum> spectrum) {
  std::lock_guard lock(partial_mutex_);
  Partial& slot = partial_[key];
  if (slot.spectrum && slot.owner != &owner &&
      slot.spectrum->basis.size() >= spectrum->basis.size())
    return;
  slot = {&owner, std::move(spectrum)};
}

void Service::drop_partial(const std::string& key, const JobControl& owner) {
  std::lock_guard lock(partial_mutex_);
  auto it = partial_.find(key);
  if (it != partial_.end() && it->second.owner == &owner) partial_.erase(it);
}

std::shared_ptr<const Spectrum> Service::complete_spectrum(const std::string& id,
                                                           LaplacianKind laplacian, MassKind mass,
                                                           BasisPrecision precision) {
  info(id);
  const std::string name = spectrum_name(laplacian, mass, precision);
  const std::string key = keys::spectrum(id, laplacian, mass, precision);
  const std::filesystem::path path = store_.spectrum_path(id, name, ".basis");
  const FileStamp file = file_stamp(path);
  if (auto cached = cache_.get<Spectrum>(key); cached && cached->file == file) return cached;
  if (file.size < 0) {  // never computed, or deleted by another process with its mesh
    cache_.erase_prefix(key);
    return nullptr;
  }
  // Saved by an earlier run or another process (or evicted from the cache): reload rather than
  // recompute.
  try {
    const std::uint64_t hash = mesh_content_hash(*mesh(id));
    const std::filesystem::path sidecar = store_.spectrum_path(id, name, ".json");
    // The basis, then its sidecar: a publish by another process in between gives a sidecar of
    // another k, and both are read again with publishes held off (compute_spectrum).
    const auto read_published = [&](FileStamp& stamp) {
      stamp = file_stamp(path);
      std::uint64_t saved_hash = 0;
      Eigenbasis basis = read_basis_path(path.string(), &saved_hash);
      if (saved_hash != hash || basis.laplacian != laplacian ||
          (laplacian == LaplacianKind::cotan && basis.mass_kind != mass) ||
          basis.precision() != precision)
        throw InputError("it belongs to another mesh, operator or basis precision");
      std::optional<nlohmann::json> meta;
      try {  // a garbled sidecar loses only the time the basis took, never the basis
        if (std::filesystem::exists(sidecar))
          meta = nlohmann::json::parse(read_file_bytes(sidecar.string()));
      } catch (const std::exception& e) {
        std::fprintf(stderr, "lapmesh serve: ignoring %s: %s\n", sidecar.c_str(), e.what());
      }
      // Sidecars of older versions name no k.
      const bool matches = !meta || !meta->contains("k") || meta->value("k", -1) == basis.size();
      const double seconds = meta && matches ? meta->value("computed_seconds", 0.0) : 0.0;
      // The k asked, which a cluster cut by it may have extended (sidecars of older versions
      // name none: the pairs stored).
      const int requested_k =
          meta && matches ? std::clamp(meta->value("requested_k", basis.size()), 1, basis.size())
                          : basis.size();
      return std::tuple(std::move(basis), seconds, matches, requested_k);
    };
    FileStamp stamp = file;
    auto [basis, seconds, matches, requested_k] = read_published(stamp);
    if (!matches) {
      const MeshLock lock(store_, id);
      std::tie(basis, seconds, matches, requested_k) = read_published(stamp);
    }
    return remember_spectrum(id, std::move(basis), seconds, stamp, true, requested_k);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "lapmesh serve: ignoring %s: %s\n", path.c_str(), e.what());
    return nullptr;
  }
}

std::variant<std::shared_ptr<const Spectrum>, JobSnapshot> Service::request_spectrum(
    const std::string& id, const requests::SpectrumSpec& spec) {
  const StoredMesh stored = info(id);
  const int vertices = stored.report.vertices, faces = stored.report.faces;
  const auto [laplacian, mass, k, precision] = spec;
  // k was checked against this mesh and --max-k when the request was parsed (requests/).
  if (auto cached = complete_spectrum(id, laplacian, mass, precision);
      cached && cached->basis.size() >= k)
    return cached;
  if (const std::size_t need = spectrum_job_bytes(vertices, faces, k, laplacian);
      need > options_.job_memory_bytes) {
    int fits = 0;  // the largest k that would
    for (int lo = 1, hi = k - 1; lo <= hi;) {
      const int mid = lo + (hi - lo) / 2;
      if (spectrum_job_bytes(vertices, faces, mid, laplacian) <= options_.job_memory_bytes)
        fits = mid, lo = mid + 1;
      else
        hi = mid - 1;
    }
    const auto mb = [](std::size_t bytes) { return std::to_string((bytes + (1 << 20) - 1) >> 20); };
    throw ApiError(api_errors::invalid_parameter,
                   "k = " + std::to_string(k) + " on " + std::to_string(vertices) +
                       " vertices needs about " + mb(need) +
                       " MB of working memory; a job may have " + mb(options_.job_memory_bytes) +
                       " MB (--job-memory-mb): " +
                       (fits > 0 ? "ask for at most k = " + std::to_string(fits)
                                 : std::string("this mesh is too large for any k here")));
  }
  const std::string key = keys::spectrum_job(id, laplacian, mass, precision, k);
  std::string query;
  if (laplacian == LaplacianKind::cotan) query += std::string("mass=") + to_string(mass);
  if (precision != BasisPrecision::float64)
    query += (query.empty() ? "" : "&") + std::string("basis_precision=") +
             requests::to_string(precision);
  const std::string result_url = "/api/meshes/" + id + "/spectra/" + to_string(laplacian) +
                                 (query.empty() ? std::string() : "?" + query);
  return jobs_.submit(key, result_url, [this, id, spec](JobControl& control) {
    compute_spectrum(id, spec, control);
  });
}

std::shared_ptr<const Spectrum> Service::remember_spectrum(const std::string& id, Eigenbasis basis,
                                                           double computed_seconds, FileStamp file,
                                                           bool persisted, int requested_k) {
  auto shape = mesh(id);
  auto spectrum = std::make_shared<Spectrum>();
  spectrum->coefficients = spectral_coefficients(basis, shape->positions);
  spectrum->basis = std::move(basis);
  spectrum->computed_seconds = computed_seconds;
  spectrum->requested_k = requested_k > 0 ? requested_k : spectrum->basis.size();
  spectrum->file = file;
  spectrum->persisted = persisted;
  const Eigenbasis& b = spectrum->basis;
  cache_.put<Spectrum>(keys::spectrum(id, b.laplacian, b.mass_kind, b.precision()), spectrum,
                       basis_bytes(b) + sizeof(double) * spectrum->coefficients.size());
  return spectrum;
}

void Service::compute_spectrum(const std::string& id, const requests::SpectrumSpec& spec,
                               JobControl& control) {
  const auto [laplacian, mass, k, precision] = spec;
  auto shape = mesh(id);
  // The job's working memory, reserved while it runs: it waits (cancellable) until the running
  // jobs and the uploads being parsed leave room. One alone always runs: a job larger than the
  // limit was refused at POST.
  const std::size_t need =
      spectrum_job_bytes(shape->vertex_count(), shape->face_count(), k, laplacian);
  const auto reserved = memory_.reserve(MemoryBudget::Use::job, need, [&control] {
    control.waiting(true);  // reported queued, not running
    if (control.cancel_flag()) throw Cancelled();
    return true;
  });
  control.waiting(false);
  const std::string name = spectrum_name(laplacian, mass, precision);
  SpectrumOptions options;
  options.progress = [&control](double fraction) { control.progress(fraction); };
  options.cancel = &control.cancel_flag();
  const auto start = std::chrono::steady_clock::now();
  auto elapsed = [&start] {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  };
  // The pairs locked so far (block method) are readable while the job runs, as a partial
  // spectrum with its own coefficients; the core throttles the calls. It goes away when the job
  // ends, however it ends, after the complete spectrum (if any) has been remembered.
  const std::string partial_key = keys::partial_spectrum(id, laplacian, mass, precision);
  struct DropPartial {
    Service& service;
    const std::string& key;
    const JobControl& owner;
    ~DropPartial() { service.drop_partial(key, owner); }
  } drop{*this, partial_key, control};
  // L and M from the operators cache (built once, also for the operators routes).
  const std::shared_ptr<const Operators> ops = operators(id, laplacian, mass);
  const Eigen::VectorXd& mass_diagonal = ops->mass;
  options.locked_pairs = [&](Eigen::VectorXd eigenvalues, Eigen::MatrixXd vectors) {
    auto partial = std::make_shared<Spectrum>();
    partial->basis.laplacian = laplacian;
    partial->basis.mass_kind = mass_kind_used(laplacian, mass);
    partial->basis.eigenvalues = std::move(eigenvalues);
    partial->basis.vectors = std::move(vectors);
    partial->basis.mass = mass_diagonal;
    partial->basis = with_precision(std::move(partial->basis), precision);
    partial->coefficients = spectral_coefficients(partial->basis, shape->positions);
    partial->computed_seconds = elapsed();
    partial->complete = false;
    partial->persisted = false;
    partial->requested_k = k;
    const int pairs = partial->basis.size();
    publish_partial(partial_key, control, std::move(partial));
    control.pairs(pairs);
  };
  Eigenbasis basis = requests::apply_spectrum(spec, *ops, std::move(options));
  const double seconds = elapsed();
  const int pairs = basis.size();
  if (pairs > k) control.note(requests::cluster_note(k, pairs));
  // Published as one step for every process on the data dir: under the mesh's lock, only while
  // the mesh is stored, and not over a basis of as many pairs (another server's larger k stays).
  // The sidecar goes first and names the k of the basis it describes, so a reader that reads the
  // old basis and the new sidecar in between sees that they differ (complete_spectrum); the basis
  // file's appearance is the commit point.
  const std::filesystem::path sidecar = store_.spectrum_path(id, name, ".json");
  const std::filesystem::path path = store_.spectrum_path(id, name, ".basis");
  const std::uint64_t hash = mesh_content_hash(*shape);
  FileStamp file;
  try {
    const MeshLock lock(store_, id);
    if (!store_.find(id)) mesh_deleted_during_job(id);
    if (stored_pairs(path, hash) >= pairs) {
      control.pairs(pairs);  // loaded from the file on request
      return;
    }
    store_.write_bytes(
        sidecar,
        nlohmann::json({{"computed_seconds", seconds}, {"k", pairs}, {"requested_k", k}}).dump());
    store_.write_bytes(path, write_basis_file(basis, hash, precision));
    file = file_stamp(path);
  } catch (const StorageFull& e) {
    // Minutes of work are not thrown away for want of disk: served from memory (not persisted:
    // gone when evicted or at restart, and then computed again on request).
    std::error_code ec;
    std::filesystem::remove(sidecar, ec);
    std::fprintf(stderr, "lapmesh serve: spectrum %s/%s kept in memory only: %s\n", id.c_str(),
                 name.c_str(), e.what());
    if (!store_.find(id)) mesh_deleted_during_job(id);
    remember_spectrum(id, std::move(basis), seconds, FileStamp{}, false, k);
    control.note(
        "computed, but not saved: the server's disk is full; it is served from memory "
        "until evicted or the server restarts");
    control.pairs(pairs);
    return;
  }
  remember_spectrum(id, std::move(basis), seconds, file, true, k);
  control.pairs(pairs);
}

}  // namespace lapmesh::server
