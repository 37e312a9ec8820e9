#pragma once
// The server's state behind the HTTP handlers: the mesh store, the cache of everything derived
// from a mesh, and the job queue. Handlers parse and encode; this owns what lives across requests.
// Every method throws ApiError for a request that cannot be served (unknown id, limit exceeded).
#include <algorithm>
#include <atomic>
#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

#include <Eigen/SparseCore>

#include "lapmesh/clean.h"
#include "lapmesh/laplacian.h"
#include "lapmesh/mass.h"
#include "lapmesh/mesh.h"
#include "lapmesh/operators.h"
#include "lapmesh/spectrum.h"
#include "requests/requests.h"
#include "server/cache.h"
#include "server/jobs.h"
#include "server/memory_budget.h"
#include "server/store.h"
#include "server/work_limit.h"

namespace lapmesh::server {

struct ServiceOptions {
  std::filesystem::path data_dir = "var";
  std::size_t cache_bytes = std::size_t{1024} << 20;
  int workers = 1;
  std::size_t max_upload_bytes = std::size_t{256} << 20;
  int max_vertices = 2'000'000;
  int max_k = 500;
  std::size_t max_queued_jobs = 16;
  double max_request_seconds = 30;  // compute time of one synchronous request (work_limit.h)
  // Working memory of what runs now together (memory_budget.h): the running spectrum jobs
  // (spectrum_job_bytes each) and the uploads being parsed (upload.cpp estimates each from its body
  // and face count). A job or an upload that alone needs more is refused (422, 413); one that does
  // not fit beside the running ones waits (an upload 10 s at most, then a 503).
  std::size_t job_memory_bytes = std::size_t{8192} << 20;
  std::size_t max_index_bytes = std::size_t{128} << 20;  // the store's index (store.h)
};

// Uploads whose parse needs at most kSmallUploadBytes (the estimate of upload.cpp: body + 256 bytes
// a face) do not reserve --job-memory-mb: they take their memory from an allowance of
// kSmallUploadAllowance inside the server's fixed constant, so that a small upload never waits
// behind the spectrum jobs filling --job-memory-mb. The allowance bounds their sum (at most four
// of the largest parse at once); the arithmetic is docs/http-api.md's, "The memory account".
inline constexpr std::size_t kSmallUploadBytes = std::size_t{16} << 20;
inline constexpr std::size_t kSmallUploadAllowance = std::size_t{64} << 20;

// The request bodies over 64 KiB being received reserve their size (a body of unknown length:
// the most it may decode to, --max-upload-mb) against one limit of their own, so that what
// bodies hold together is bounded, not 16 x --max-upload-mb: twice the upload limit, at least
// 64 MB (docs/http-api.md, "The memory account").
inline std::size_t body_memory_limit(std::size_t max_upload_bytes) {
  return std::max(std::size_t{64} << 20, 2 * max_upload_bytes);
}

// The largest |coordinate| an upload, start positions or an answer may have (requests.h).
using requests::kMaxCoordinate;

// An estimate of a spectrum job's peak working memory for n vertices, m faces and k pairs, from
// the solver's shapes: n doubles for each of the block method's locked pairs and Krylov workspace
// (krylov_shape, lapmesh/spectrum.h), the partial spectrum's copies of the locked pairs, and
// the operators and factorisation; n x n matrices for the dense solve of small meshes. The robust
// Laplacian's assembly comes first and is freed before the solve: its job needs the larger of the
// two, and its assembly's temporaries scale with the faces (kRobustBytesPerFace). A float32 job
// (basis_precision) needs as much as a float64 one, so the estimate does not ask which: it solves
// in doubles, and each partial spectrum is made in doubles before it is cast, beside the float32
// copy published before it (docs/http-api.md#memory: the measured peaks).
std::size_t spectrum_job_bytes(int vertices, int faces, int k, LaplacianKind laplacian);

// The robust Laplacian's temporaries per face (robust_laplacian.cpp): the tufted cover's six
// halfedges (next, tail, twin, edge), its three edges' lengths and halfedges, the flip queue and
// the weighted edges assembled into L. Measured peak RSS over the mesh held: 263 bytes a face
// (docs/http-api.md, job memory).
inline constexpr std::size_t kRobustBytesPerFace = 270;

// What a spectrum job's solve costs beyond its n-sized arrays (CHOLMOD's and the threads'
// buffers): part of spectrum_job_bytes. Measured as what the jobs of meshes of 3k-6k vertices
// used beyond their columns: about 2 MiB.
inline constexpr std::size_t kJobFixedBytes = std::size_t{2} << 20;

// A mesh's L and the diagonal of M (ones for the graph Laplacian), cached together: the spectrum
// jobs and the operators routes share them, and the robust Laplacian is built once for both.
using Operators = LaplaceOperators;

// A file's modification time and size; equal stamps mean the file was not replaced.
struct FileStamp {
  std::int64_t modified_ns = -1;  // -1: no such file
  std::int64_t size = -1;
  bool operator==(const FileStamp&) const = default;
};
FileStamp file_stamp(const std::filesystem::path& path);

struct Spectrum {
  Eigenbasis basis;
  Eigen::MatrixX3d coefficients;  // spectral_coefficients of the mesh's positions (filters.h)
  double computed_seconds = 0.0;  // for a partial one: since its job started
  // False for the pairs a running job has locked so far (the first of the requested_k it will
  // have); a partial basis is as usable as a complete one of its size.
  bool complete = true;
  // The k asked for (the job's, or the one the basis file was computed for): the basis has more
  // pairs when k cut a cluster of equal eigenvalues, which is returned whole.
  int requested_k = 0;
  // False when its basis file could not be written (a full disk): it lives in the cache only,
  // until evicted or the server stops.
  bool persisted = true;
  // The basis file it was read from or saved to (none for a partial one). Another process
  // sharing the data dir may replace that file (a larger k) or delete it (with its mesh): a cached
  // spectrum is served only while the file is unchanged.
  FileStamp file;
};

class Service {
 public:
  explicit Service(ServiceOptions options);
  const ServiceOptions& options() const { return options_; }

  struct Upload {
    StoredMesh mesh;
    bool created;  // false when the same bytes were stored before
  };
  // Parses, welds, validates and stores an upload (400 malformed, 413 over --max-vertices). The
  // weld is stored with it: the mesh is read back welded the same way (the same vertex ids).
  Upload upload(std::string_view bytes, std::string name, const WeldOptions& weld = {});
  std::vector<StoredMesh> list(const std::pair<double, std::string>& after,
                               std::size_t count) const {
    return store_.list(after, count);
  }
  StoredMesh info(const std::string& id) const;
  void remove(const std::string& id);

  // The cleaned mesh, from the cache or the store.
  std::shared_ptr<const Mesh> mesh(const std::string& id);
  std::shared_ptr<const Operators> operators(const std::string& id, LaplacianKind laplacian,
                                             MassKind mass);

  // What can be read now for this mesh, operator and basis precision (a float32 spectrum is
  // another spectrum, computed, cached and stored apart): the largest complete eigenbasis
  // (memory, then disk), or the pairs a running job has locked when those are more; null if
  // neither.
  std::shared_ptr<const Spectrum> spectrum(const std::string& id, LaplacianKind laplacian,
                                           MassKind mass, BasisPrecision precision);
  // Only the largest complete eigenbasis, or null.
  std::shared_ptr<const Spectrum> complete_spectrum(const std::string& id, LaplacianKind laplacian,
                                                    MassKind mass, BasisPrecision precision);
  // A cached spectrum with at least spec.k pairs, or the job computing one (shared with any
  // identical request in flight). 422 for k out of range, 503 when the queue is full.
  std::variant<std::shared_ptr<const Spectrum>, JobSnapshot> request_spectrum(
      const std::string& id, const requests::SpectrumSpec& spec);

  Cache& cache() { return cache_; }
  JobQueue& jobs() { return jobs_; }
  const MeshStore& store() const { return store_; }
  WorkLimit& work_limit() { return work_limit_; }
  // The working memory reserved by running jobs and parsing uploads (--job-memory-mb).
  const MemoryBudget& memory() const { return memory_; }
  // The small uploads' allowance (kSmallUploadAllowance), apart from memory().
  const MemoryBudget& small_upload_memory() const { return small_upload_memory_; }
  // What request bodies being received reserve (body_memory_limit), apart from both.
  MemoryBudget& body_memory() { return body_memory_; }
  // Uploads of at least kLargeUpload bytes handled so far, stored or refused (the memory trimmer
  // gives their memory back after them).
  std::uint64_t large_uploads() const { return large_uploads_; }
  static constexpr std::size_t kLargeUpload = std::size_t{16} << 20;

 private:
  void compute_spectrum(const std::string& id, const requests::SpectrumSpec& spec,
                        JobControl& control);
  std::shared_ptr<const Spectrum> remember_spectrum(const std::string& id, Eigenbasis basis,
                                                    double computed_seconds, FileStamp file,
                                                    bool persisted = true, int requested_k = 0);
  // The newest partial spectrum per "id/operator", with the job that publishes it: a job only
  // replaces its own or a smaller one and removes only its own when it ends.
  struct Partial {
    const JobControl* owner = nullptr;
    std::shared_ptr<const Spectrum> spectrum;
  };
  void publish_partial(const std::string& key, const JobControl& owner,
                       std::shared_ptr<const Spectrum> spectrum);
  void drop_partial(const std::string& key, const JobControl& owner);
  std::shared_ptr<const Spectrum> partial_spectrum(const std::string& key) const;

  ServiceOptions options_;
  MeshStore store_;
  Cache cache_;
  WorkLimit work_limit_;
  MemoryBudget memory_;
  MemoryBudget small_upload_memory_{kSmallUploadAllowance};
  MemoryBudget body_memory_;
  mutable std::mutex partial_mutex_;
  std::map<std::string, Partial> partial_;
  std::atomic<std::uint64_t> large_uploads_{0};
  JobQueue jobs_;  // last: its destructor joins the workers, which use the members above
};

// "cotan.voronoi", "graph", "robust.barycentric" (either mass: mass_kind_used): how operators
// are named in keys, and float64 spectra in keys and file names.
std::string operator_name(LaplacianKind laplacian, MassKind mass);
// A spectrum's name in keys and file names: operator_name for a float64 basis, "float32." before
// it for a float32 one (cache_keys.h).
std::string spectrum_name(LaplacianKind laplacian, MassKind mass, BasisPrecision precision);

}  // namespace lapmesh::server
