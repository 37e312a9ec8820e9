#pragma once
// The content-addressed, crash-safe store under --data-dir:
//   meshes/<id>.json   what the listing needs (name, format, size, report), written first
//   meshes/<id>.mesh   the uploaded bytes; a mesh exists exactly when this file does
//   spectra/<id>.<kind>.json, spectra/<id>.<kind>.basis  computed eigenbases (basis last)
// Every file is written to a temporary name, fsynced, renamed into place and its directory
// fsynced, so an acknowledged write survives kill -9 and a half-written one never appears.
// Ids come from content hashes and are validated before they become file names: nothing a
// request sends reaches the file system as a path.
//
// Several processes may share one data dir (replicas over one volume): the files are the truth
// and the in-memory index only remembers the sidecars read. find() checks that the .mesh file
// exists and reads the sidecar of a mesh another process stored; list() rescans the folder when
// it changed (its modification time). So
// an upload acknowledged by one process is found by every other, and a mesh deleted by one is
// gone for all at their next request. Uploads, deletes and spectrum publishes of one mesh are
// ordered across processes by a lock file (MeshLock): no interleaving of two servers leaves a
// .mesh file without its sidecar, nor removes what an acknowledged upload wrote.
#include <chrono>
#include <cstdint>
#include <ctime>
#include <filesystem>
#include <mutex>
#include <optional>
#include <set>
#include <string>
#include <string_view>
#include <unordered_map>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "lapmesh/error.h"
#include "lapmesh/report.h"

namespace lapmesh::server {

// A write failed for lack of space (ENOSPC, EDQUOT): answered 507, its temporary file removed.
class StorageFull : public IoError {
 public:
  using IoError::IoError;
};

// 32 lowercase hex digits: the first 128 bits of the SHA-256 of the uploaded bytes.
std::string content_id(std::string_view bytes);
// A stored mesh's id: content_id of its bytes when welded "exact" (the default), else of the bytes
// followed by the weld's text, so that one file stored with two welds is two meshes.
std::string mesh_id(std::string_view bytes, const std::string& weld);
bool is_valid_id(std::string_view id);

struct StoredMesh {
  std::string id;
  std::string name;
  std::string format;
  std::uint64_t bytes = 0;
  MeshReport report;           // as stored: at most kMaxWarnings warnings (bounded_report)
  double created = 0;          // upload time (the sidecar's): with the id, the listing's order
  std::string weld = "exact";  // how it is welded when read (requests::weld_text)
};

// The bounds of a stored mesh's entry in the index, on what an upload makes and on what a
// sidecar (perhaps another process's, perhaps damaged or hostile) is decoded from: a sidecar over
// kMaxSidecarBytes is not read, a name is cut to kMaxNameBytes, a report is decoded into its
// fields with at most kMaxWarnings warnings of kMaxWarningBytes each. An entry then holds at most
// about 5 KiB (index_entry_bytes), a tiny mesh's about 0.5 KiB.
inline constexpr std::size_t kMaxSidecarBytes = 16 * 1024;
inline constexpr std::size_t kMaxNameBytes = 200;
inline constexpr std::size_t kMaxWarnings = 16;
inline constexpr std::size_t kMaxWarningBytes = 256;

// Inputs: a mesh's report.
// Outputs: the report with its warnings bounded as above.
MeshReport bounded_report(MeshReport report);
// Inputs: a report as a sidecar holds it (to_json(MeshReport); older versions lack some fields,
// read as 0).
// Outputs: the report, bounded. Throws nlohmann::json::exception when a field has the wrong type.
MeshReport report_from_json(const nlohmann::json& report);

// What a stored mesh's entry holds in the index (its strings, its report, the nodes of the
// index's two tables).
std::size_t index_entry_bytes(const StoredMesh& mesh);

class MeshStore;

// Holds the changes of one mesh (upload, delete, quarantine, spectrum publish) against this
// process's threads (a mutex) and every other process on the data dir (flock on
// locks/<first two hex digits of the id>.lock: 256 files, never removed, so no lock is lost to a
// file deleted under it). Not reentrant.
class MeshLock {
 public:
  MeshLock(const MeshStore& store, const std::string& id);
  ~MeshLock();
  MeshLock(const MeshLock&) = delete;
  MeshLock& operator=(const MeshLock&) = delete;

 private:
  std::unique_lock<std::mutex> thread_lock_;
  int fd_ = -1;
};

class MeshStore {
 public:
  // Creates the folders, removes temporary files left by a crash and indexes what is stored.
  // The index holds at most `index_limit` bytes (index_entry_bytes summed): an upload that would
  // pass it is an ApiError 507 naming --max-index-mb, and nothing is stored; meshes other processes
  // stored beyond it are found (their sidecar read on each request) but not listed.
  explicit MeshStore(std::filesystem::path data_dir,
                     std::size_t index_limit = std::size_t{128} << 20);

  // Stores the mesh unless present. Returns what is stored under the id (an earlier upload's
  // entry when the same bytes were stored before) and whether this call stored it.
  std::pair<StoredMesh, bool> put(const StoredMesh& meta, std::string_view bytes);
  std::optional<StoredMesh> find(const std::string& id) const;
  // Up to `count` meshes after the position (created, id) in upload order ({-inf, ""}: from
  // the first); O(count) once the index agrees with the folder.
  std::vector<StoredMesh> list(const std::pair<double, std::string>& after,
                               std::size_t count) const;
  // The uploaded bytes; nullopt when the mesh is not stored (or was deleted meanwhile).
  std::optional<std::string> read_bytes(const std::string& id) const;
  // Removes the mesh and everything computed from it; false if it was not stored.
  bool remove(const std::string& id);
  // Moves a stored mesh whose bytes are not what was stored out of the way (meshes/<id>.corrupt,
  // kept for inspection) and forgets it: from then on it is unknown, like a deleted one.
  void quarantine(const std::string& id);

  // Eigenbasis files: `kind` is "cotan.voronoi", "graph", ... (never request text), `extension`
  // ".basis" (basis_file.h) or ".json" (what else is known about it).
  std::filesystem::path spectrum_path(const std::string& id, const std::string& kind,
                                      const char* extension) const;
  // Removes every spectrum file of the mesh, basis files first: a sidecar never outlives its
  // basis for a reader. The caller holds the mesh's MeshLock.
  void remove_spectra(const std::string& id);
  // Writes the bytes atomically to `final_path`. A failed write leaves nothing behind (its
  // temporary file is removed at once, not at the next start) and throws IoError, StorageFull
  // when the disk or quota is full.
  void write_bytes(const std::filesystem::path& final_path, std::string_view bytes);

  const std::filesystem::path& data_dir() const { return data_dir_; }
  // The index's bytes now and their limit.
  std::size_t index_bytes() const;
  std::size_t index_limit() const { return index_limit_; }

 private:
  std::filesystem::path mesh_path(const std::string& id, const char* extension) const;
  std::filesystem::path temporary_name(const std::filesystem::path& final_path);

  friend class MeshLock;

  // Reads the sidecar of a mesh another process stored and adds it to the index if it fits.
  std::optional<StoredMesh> index_from_disk(const std::string& id) const;
  // Makes the index agree with the folder if the folder changed since it last did.
  void refresh_index() const;
  // The index's entries (mutex_ held). False when the mesh does not fit within index_limit_.
  bool add_to_index(StoredMesh mesh) const;
  void drop_from_index(const std::string& id) const;

  std::filesystem::path data_dir_, meshes_dir_, spectra_dir_, locks_dir_;
  // MeshLock's in-process part: flock excludes other processes, and on NFS (where flock is a
  // per-process fcntl lock) not this process's other threads.
  mutable std::mutex changing_;
  mutable std::mutex mutex_;  // the index, seen_change_ and temp_counter_
  mutable std::unordered_map<std::string, StoredMesh> by_id_;
  mutable std::set<std::pair<double, std::string>> order_;  // (created, id): upload order
  mutable std::size_t index_bytes_ = 0;                     // index_entry_bytes summed
  std::size_t index_limit_;
  mutable std::optional<timespec> seen_change_;  // the folder's time the index agrees with
  mutable std::chrono::steady_clock::time_point scanned_at_;  // when the folder was last read
  std::uint64_t temp_counter_ = 0;
  std::string temp_tag_;  // pid and a random number: unique among processes on one volume
};

}  // namespace lapmesh::server
