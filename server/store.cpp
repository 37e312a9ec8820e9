#include "server/store.h"

#include <dirent.h>
#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <random>
#include <sstream>

#include <openssl/evp.h>

#include "lapmesh/error.h"
#include "lapmesh/io/read_mesh.h"
#include "requests/json_encode.h"
#include "server/api_error.h"
#include "server/held_bytes.h"

namespace lapmesh::server {
namespace fs = std::filesystem;
namespace {

// Any failure to persist is the server's problem, not the client's: an IoError (500, logged with
// the path, answered without it).
[[noreturn]] void fail(const std::string& what, const fs::path& path, int error = 0) {
  const std::string message = what + " '" + path.string() + "'" +
                              (error != 0 ? std::string(": ") + std::strerror(error) : "");
  if (error == ENOSPC || error == EDQUOT) throw StorageFull(message);
  throw IoError(message);
}

void fsync_path(const fs::path& path, int flags) {
  const int fd = ::open(path.c_str(), flags);
  if (fd < 0) fail("cannot open for fsync", path, errno);
  const int status = ::fsync(fd);
  const int error = errno;
  ::close(fd);
  if (status != 0) fail("fsync failed for", path, error);
}

// The bytes into a new file, flushed to the disk. With the system calls rather than a stream:
// the error number is what tells a full disk apart.
void write_new_file(const fs::path& path, std::string_view bytes) {
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
  if (fd < 0) fail("cannot create", path, errno);
  int error = 0;
  for (std::size_t written = 0; written < bytes.size() && error == 0;) {
    const ssize_t n = ::write(fd, bytes.data() + written, bytes.size() - written);
    if (n > 0)
      written += static_cast<std::size_t>(n);
    else if (n < 0 && errno != EINTR)
      error = errno;
  }
  if (error == 0 && ::fsync(fd) != 0) error = errno;
  if (::close(fd) != 0 && error == 0) error = errno;  // NFS reports a full disk here
  if (error != 0) fail("cannot write", path, error);
}

const char kTempSuffix[] = ".tmp";

// What a crash left behind, rather than another process's write in progress: a temporary file or
// a sidecar without its mesh file, untouched for this long.
constexpr auto kStaleAfter = std::chrono::minutes(15);

bool is_stale(const fs::path& path) {
  std::error_code ec;
  const auto written = fs::last_write_time(path, ec);
  return !ec && fs::file_time_type::clock::now() - written > kStaleAfter;
}

// A sidecar's JSON, refused past kMaxSidecarBytes before it is read and past a nesting no
// sidecar has (a report is three levels deep) while it is parsed.
nlohmann::json parse_sidecar(const fs::path& path) {
  std::error_code ec;
  const std::uintmax_t size = fs::file_size(path, ec);
  if (ec) throw IoError("cannot read its size: " + ec.message());
  if (size > kMaxSidecarBytes)
    throw InputError(std::to_string(size) + " bytes, more than a sidecar's " +
                     std::to_string(kMaxSidecarBytes));
  constexpr int kMaxDepth = 4;
  return nlohmann::json::parse(read_file_bytes(path.string()),
                               [](int depth, nlohmann::json::parse_event_t, nlohmann::json&) {
                                 if (depth > kMaxDepth)
                                   throw InputError("nested deeper than a sidecar");
                                 return true;
                               });
}

// A text field of a sidecar: a string of at most `limit` bytes, else the sidecar is refused.
std::string short_text(const nlohmann::json& meta, const char* key, std::size_t limit,
                       const char* fallback = nullptr) {
  if (fallback && !meta.contains(key)) return fallback;
  const std::string text = meta.at(key).get<std::string>();
  if (text.size() > limit) throw InputError(std::string(key) + " is too long");
  return text;
}

std::optional<StoredMesh> read_sidecar(const std::string& id, const fs::path& path) {
  try {
    const nlohmann::json meta = parse_sidecar(path);
    StoredMesh mesh{id,
                    capped_utf8(meta.at("name").get<std::string>(), kMaxNameBytes),
                    short_text(meta, "format", 16),
                    meta.at("bytes").get<std::uint64_t>(),
                    report_from_json(meta.at("report")),
                    meta.value("created", 0.0)};
    // Sidecars written before welding was chosen name none.
    mesh.weld = short_text(meta, "weld", 64, "exact");
    return mesh;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "lapmesh serve: skipping %s: %s\n", path.c_str(), e.what());
    return std::nullopt;
  }
}

// The first 16 bytes of a digest in hex.
std::string hex_id(const unsigned char* digest) {
  static const char hex[] = "0123456789abcdef";
  std::string id;
  for (int i = 0; i < 16; ++i) {
    id += hex[digest[i] >> 4];
    id += hex[digest[i] & 15];
  }
  return id;
}

}  // namespace

std::string content_id(std::string_view bytes) {
  unsigned char digest[EVP_MAX_MD_SIZE];
  unsigned int length = 0;
  if (EVP_Digest(bytes.data(), bytes.size(), digest, &length, EVP_sha256(), nullptr) != 1)
    throw std::runtime_error("SHA-256 failed");
  return hex_id(digest);
}

std::string mesh_id(std::string_view bytes, const std::string& weld) {
  if (weld == "exact") return content_id(bytes);
  EVP_MD_CTX* context = EVP_MD_CTX_new();
  unsigned char digest[EVP_MAX_MD_SIZE];
  unsigned int length = 0;
  const std::string suffix = std::string("\0lapmesh weld=", 14) + weld;
  const bool ok = context && EVP_DigestInit_ex(context, EVP_sha256(), nullptr) == 1 &&
                  EVP_DigestUpdate(context, bytes.data(), bytes.size()) == 1 &&
                  EVP_DigestUpdate(context, suffix.data(), suffix.size()) == 1 &&
                  EVP_DigestFinal_ex(context, digest, &length) == 1;
  EVP_MD_CTX_free(context);
  if (!ok) throw std::runtime_error("SHA-256 failed");
  return hex_id(digest);
}

MeshReport bounded_report(MeshReport report) {
  if (report.warnings.size() > kMaxWarnings) report.warnings.resize(kMaxWarnings);
  for (std::string& warning : report.warnings) warning = capped_utf8(warning, kMaxWarningBytes);
  return report;
}

MeshReport report_from_json(const nlohmann::json& json) {
  if (!json.is_object()) throw std::invalid_argument("the report is not an object");
  MeshReport report;
  const auto count = [&json](const char* key, int& field) {
    if (json.contains(key)) field = json[key].get<int>();
  };
  count("vertices", report.vertices);
  count("faces", report.faces);
  count("components", report.components);
  count("boundary_loops", report.boundary_loops);
  count("non_manifold_edges", report.non_manifold_edges);
  count("non_manifold_vertices", report.non_manifold_vertices);
  count("degenerate_faces", report.degenerate_faces);
  count("negative_cotan_weights", report.negative_cotan_weights);
  count("welded_vertices", report.welded_vertices);
  count("removed_unreferenced_vertices", report.removed_unreferenced_vertices);
  count("removed_repeated_index_faces", report.removed_repeated_index_faces);
  report.area = json.value("area", 0.0);
  if (json.contains("bbox")) {
    for (const auto& [corner, point] :
         {std::pair{"min", &report.bbox_min}, {"max", &report.bbox_max}}) {
      const auto xyz = json["bbox"].at(corner).get<std::vector<double>>();
      if (xyz.size() != 3) throw std::invalid_argument("a bbox corner is not three numbers");
      *point = Eigen::Vector3d(xyz[0], xyz[1], xyz[2]);
    }
  }
  for (const nlohmann::json& warning : json.value("warnings", nlohmann::json::array())) {
    if (report.warnings.size() == kMaxWarnings) break;
    report.warnings.push_back(warning.get<std::string>());
  }
  return bounded_report(std::move(report));
}

std::size_t index_entry_bytes(const StoredMesh& mesh) {
  // by_id_'s node (a link, its key and value, the hash) and bucket, order_'s tree node.
  constexpr std::size_t kNodes =
      allocation_bytes(2 * sizeof(void*) + sizeof(std::pair<const std::string, StoredMesh>)) +
      sizeof(void*) + allocation_bytes(4 * sizeof(void*) + sizeof(std::pair<double, std::string>));
  std::size_t bytes = kNodes + 2 * string_heap_bytes(mesh.id) + string_heap_bytes(mesh.name) +
                      string_heap_bytes(mesh.format) + string_heap_bytes(mesh.weld);
  if (mesh.report.warnings.capacity() > 0)
    bytes += allocation_bytes(sizeof(std::string) * mesh.report.warnings.capacity());
  for (const std::string& warning : mesh.report.warnings) bytes += string_heap_bytes(warning);
  return bytes;
}

bool is_valid_id(std::string_view id) {
  return id.size() == 32 && std::all_of(id.begin(), id.end(), [](char c) {
           return (c >= '0' && c <= '9') || (c >= 'a' && c <= 'f');
         });
}

MeshLock::MeshLock(const MeshStore& store, const std::string& id) : thread_lock_(store.changing_) {
  if (!is_valid_id(id)) throw std::logic_error("unvalidated mesh id reached the store");
  const fs::path path = store.locks_dir_ / (id.substr(0, 2) + ".lock");
  fd_ = ::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (fd_ < 0) fail("cannot open the lock file", path, errno);
  int status;
  do status = ::flock(fd_, LOCK_EX);
  while (status != 0 && errno == EINTR);
  if (status != 0) {
    const int error = errno;
    ::close(fd_);
    fail("cannot lock", path, error);
  }
}

MeshLock::~MeshLock() { ::close(fd_); }  // closing the descriptor releases its flock

MeshStore::MeshStore(fs::path data_dir, std::size_t index_limit)
    : data_dir_(std::move(data_dir)),
      meshes_dir_(data_dir_ / "meshes"),
      spectra_dir_(data_dir_ / "spectra"),
      locks_dir_(data_dir_ / "locks"),
      index_limit_(index_limit) {
  // Replicas in containers all run as pid 1: the pid alone would not keep temporary names apart.
  temp_tag_ = std::to_string(::getpid()) + "-" + std::to_string(std::random_device{}()) + "-";
  std::error_code ec;
  for (const fs::path& dir : {meshes_dir_, spectra_dir_, locks_dir_}) {
    fs::create_directories(dir, ec);
    if (ec) fail("cannot create data folder", dir);
  }
  for (const fs::path& dir : {meshes_dir_, spectra_dir_}) {
    for (const auto& entry : fs::directory_iterator(dir)) {
      const fs::path& path = entry.path();
      // A write cut short by a crash (a younger one may be another process's, still writing).
      if (path.extension() == kTempSuffix && is_stale(path)) fs::remove(path, ec);
    }
  }
  for (const auto& entry : fs::directory_iterator(meshes_dir_)) {
    const fs::path& path = entry.path();
    if (path.extension() != ".json") continue;
    const std::string id = path.stem().string();
    if (!is_valid_id(id)) continue;
    if (!fs::exists(mesh_path(id, ".mesh"))) {
      // The upload died between its two files: never acknowledged (or another process's, when
      // young).
      if (is_stale(path)) fs::remove(path, ec);
      continue;
    }
    if (auto mesh = read_sidecar(id, path)) add_to_index(std::move(*mesh));
  }
}

bool MeshStore::add_to_index(StoredMesh mesh) const {
  if (by_id_.count(mesh.id)) return true;
  const std::size_t bytes = index_entry_bytes(mesh);
  if (index_bytes_ + bytes > index_limit_) return false;
  index_bytes_ += bytes;
  order_.emplace(mesh.created, mesh.id);
  std::string id = mesh.id;
  by_id_.emplace(std::move(id), std::move(mesh));
  return true;
}

void MeshStore::drop_from_index(const std::string& id) const {
  const auto it = by_id_.find(id);
  if (it == by_id_.end()) return;
  index_bytes_ -= index_entry_bytes(it->second);
  order_.erase({it->second.created, id});
  by_id_.erase(it);
}

std::size_t MeshStore::index_bytes() const {
  std::lock_guard lock(mutex_);
  return index_bytes_;
}

fs::path MeshStore::mesh_path(const std::string& id, const char* extension) const {
  if (!is_valid_id(id)) throw std::logic_error("unvalidated mesh id reached the store");
  return meshes_dir_ / (id + extension);
}

fs::path MeshStore::spectrum_path(const std::string& id, const std::string& kind,
                                  const char* extension) const {
  if (!is_valid_id(id)) throw std::logic_error("unvalidated mesh id reached the store");
  return spectra_dir_ / (id + "." + kind + extension);
}

void MeshStore::remove_spectra(const std::string& id) {
  std::error_code ec;
  std::vector<fs::path> files;
  for (const auto& entry : fs::directory_iterator(spectra_dir_, ec))
    if (entry.path().filename().string().rfind(id + ".", 0) == 0) files.push_back(entry.path());
  // A basis file is what makes a spectrum exist: it goes before its sidecar.
  std::stable_partition(files.begin(), files.end(),
                        [](const fs::path& path) { return path.extension() == ".basis"; });
  for (const fs::path& path : files) fs::remove(path, ec);
}

fs::path MeshStore::temporary_name(const fs::path& final_path) {
  std::lock_guard lock(mutex_);
  return fs::path(final_path.string() + "." + temp_tag_ + std::to_string(++temp_counter_) +
                  kTempSuffix);
}

void MeshStore::write_bytes(const fs::path& final_path, std::string_view bytes) {
  const fs::path tmp = temporary_name(final_path);
  std::error_code ec;
  try {
    write_new_file(tmp, bytes);
  } catch (const IoError&) {
    fs::remove(tmp, ec);  // a full disk must not stay full of what failed
    throw;
  }
  fs::rename(tmp, final_path, ec);
  if (ec) {
    const int error = ec.value();
    fs::remove(tmp, ec);
    fail("cannot rename into", final_path, error);
  }
  fsync_path(final_path.parent_path(), O_RDONLY | O_DIRECTORY);
}

std::pair<StoredMesh, bool> MeshStore::put(const StoredMesh& meta, std::string_view bytes) {
  // One upload or delete of a mesh at a time, in every process, keeps "exists" and "written" in
  // step; they are rare next to reads, which take no part in this lock.
  const MeshLock mesh_lock(*this, meta.id);
  if (auto stored = find(meta.id)) return {std::move(*stored), false};
  StoredMesh stored = meta;  // with the bounds a sidecar is read with
  stored.name = capped_utf8(meta.name, kMaxNameBytes);
  stored.report = bounded_report(meta.report);
  stored.created =
      std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
  {
    std::lock_guard lock(mutex_);
    if (index_bytes_ + index_entry_bytes(stored) > index_limit_) {
      const auto mb = [](std::size_t bytes) { return std::to_string(bytes >> 20); };
      throw ApiError(api_errors::insufficient_storage,
                     "the store's index is full: its " + std::to_string(by_id_.size()) +
                         " meshes hold " + mb(index_bytes_) + " MB of the " + mb(index_limit_) +
                         " MB it may (--max-index-mb); nothing was stored: delete meshes or "
                         "raise the limit");
    }
  }
  const nlohmann::json sidecar = {{"name", stored.name},   {"format", stored.format},
                                  {"bytes", stored.bytes}, {"report", to_json(stored.report)},
                                  {"weld", stored.weld},   {"created", stored.created}};
  // Sidecar first: the .mesh file's appearance is the commit point.
  write_bytes(mesh_path(meta.id, ".json"), sidecar.dump());
  try {
    write_bytes(mesh_path(meta.id, ".mesh"), bytes);
  } catch (const IoError&) {
    std::error_code ec;
    fs::remove(mesh_path(meta.id, ".json"), ec);  // a sidecar without its mesh is no upload
    throw;
  }
  std::lock_guard lock(mutex_);
  add_to_index(stored);  // unless a find() meanwhile indexed it from the disk
  return {stored, true};
}

std::optional<StoredMesh> MeshStore::index_from_disk(const std::string& id) const {
  auto found = read_sidecar(id, mesh_path(id, ".json"));
  if (!found) return std::nullopt;
  std::lock_guard lock(mutex_);
  add_to_index(*found);  // when full, found by reading its sidecar again on each request
  return found;
}

std::optional<StoredMesh> MeshStore::find(const std::string& id) const {
  if (!is_valid_id(id)) return std::nullopt;
  // The .mesh file is the commit point, for this process and every other sharing the folder.
  std::error_code ec;
  const bool stored = fs::exists(mesh_path(id, ".mesh"), ec);
  {
    std::lock_guard lock(mutex_);
    const auto it = by_id_.find(id);
    if (it != by_id_.end() && stored) return it->second;
    drop_from_index(id);  // deleted by another process, if indexed
    if (!stored) return std::nullopt;
  }
  return index_from_disk(id);  // stored by another process
}

namespace {
// When the folder last changed (a file created, renamed or removed in it), to the nanosecond.
std::optional<timespec> changed_at(const fs::path& dir) {
  struct stat info {};
  if (::stat(dir.c_str(), &info) != 0) return std::nullopt;
  return info.st_mtim;
}
bool same_time(const timespec& a, const timespec& b) {
  return a.tv_sec == b.tv_sec && a.tv_nsec == b.tv_nsec;
}
}  // namespace

void MeshStore::refresh_index() const {
  // Another process may have stored or deleted meshes: the folder's modification time says
  // whether it changed since the index was last made to agree with it. The kernel stamps it from
  // a coarse clock (a tick of up to 10 ms), so two changes within one tick share a time: a time
  // younger than kSettled is not trusted, and the next listing looks at the folder again. An NFS
  // client caches a folder's attributes for up to a minute: the folder is read anyway every
  // kRescan.
  constexpr auto kSettled = std::chrono::milliseconds(100);
  constexpr auto kRescan = std::chrono::seconds(10);
  const std::optional<timespec> before = changed_at(meshes_dir_);
  const auto now = std::chrono::steady_clock::now();
  {
    std::lock_guard lock(mutex_);
    if (before && seen_change_ && same_time(*before, *seen_change_) && now - scanned_at_ < kRescan)
      return;
  }
  // readdir rather than fs::directory_iterator: a path object per file made a rescan of 64,000
  // files cost more than the listing it was for.
  std::vector<std::string> on_disk;
  if (DIR* dir = ::opendir(meshes_dir_.c_str())) {
    constexpr std::string_view kMesh = ".mesh";
    while (const dirent* entry = ::readdir(dir)) {
      const std::string_view name = entry->d_name;
      if (name.size() == 32 + kMesh.size() && name.substr(32) == kMesh &&
          is_valid_id(name.substr(0, 32)))
        on_disk.emplace_back(name.substr(0, 32));
    }
    ::closedir(dir);
  }
  std::sort(on_disk.begin(), on_disk.end());
  std::vector<std::string> unknown;
  {
    std::lock_guard lock(mutex_);
    std::vector<std::string> gone;
    for (const auto& [id, mesh] : by_id_)
      if (!std::binary_search(on_disk.begin(), on_disk.end(), id)) gone.push_back(id);
    for (const std::string& id : gone) drop_from_index(id);
    for (const std::string& id : on_disk)
      if (!by_id_.count(id)) unknown.push_back(id);
  }
  for (const std::string& id : unknown) index_from_disk(id);
  const auto stamped = std::chrono::system_clock::time_point(
      std::chrono::duration_cast<std::chrono::system_clock::duration>(
          std::chrono::seconds(before ? before->tv_sec : 0) +
          std::chrono::nanoseconds(before ? before->tv_nsec : 0)));
  std::lock_guard lock(mutex_);
  scanned_at_ = now;
  if (before && std::chrono::system_clock::now() - stamped > kSettled)
    seen_change_ = before;
  else
    seen_change_.reset();
}

std::vector<StoredMesh> MeshStore::list(const std::pair<double, std::string>& after,
                                        std::size_t count) const {
  refresh_index();
  std::vector<StoredMesh> meshes;
  std::lock_guard lock(mutex_);
  for (auto it = order_.upper_bound(after); it != order_.end() && meshes.size() < count; ++it)
    meshes.push_back(by_id_.at(it->second));
  return meshes;
}

std::optional<std::string> MeshStore::read_bytes(const std::string& id) const {
  // Unlocked on the usual path: a file being deleted stays readable once open. One that cannot
  // be opened is looked at again with uploads and deletes held off: deleted (no longer indexed),
  // re-uploaded meanwhile, or the server's problem.
  const fs::path path = mesh_path(id, ".mesh");
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    const MeshLock mesh_lock(*this, id);
    if (!find(id)) return std::nullopt;
    in.open(path, std::ios::binary);
    if (!in) fail("cannot open the stored mesh", path);
  }
  std::ostringstream bytes;
  bytes << in.rdbuf();
  if (in.bad()) fail("cannot read the stored mesh", path);
  return std::move(bytes).str();
}

void MeshStore::quarantine(const std::string& id) {
  const MeshLock mesh_lock(*this, id);
  {
    std::lock_guard lock(mutex_);
    drop_from_index(id);
  }
  std::error_code ec;
  fs::rename(mesh_path(id, ".mesh"), mesh_path(id, ".corrupt"), ec);
  fs::remove(mesh_path(id, ".json"), ec);
  remove_spectra(id);
}

bool MeshStore::remove(const std::string& id) {
  const MeshLock mesh_lock(*this, id);
  if (!find(id)) return false;  // (a mesh another process stored is read from its sidecar)
  {
    std::lock_guard lock(mutex_);
    drop_from_index(id);
  }
  std::error_code ec;
  // The .mesh file goes first: once it is gone the mesh no longer exists, whatever else remains.
  fs::remove(mesh_path(id, ".mesh"), ec);
  fs::remove(mesh_path(id, ".json"), ec);
  remove_spectra(id);
  fsync_path(meshes_dir_, O_RDONLY | O_DIRECTORY);
  return true;
}

}  // namespace lapmesh::server
