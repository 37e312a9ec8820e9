#include "server/store.h"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <sstream>

#include <openssl/evp.h>

#include "core/error.h"
#include "core/io/read_mesh.h"

namespace lapmesh::server {
namespace fs = std::filesystem;
namespace {

// Any failure to persist is the server's problem, not the client's: an IoError (500, logged with
// the path, answered without it).
[[noreturn]] void fail(const std::string& what, const fs::path& path) {
  throw IoError(what + " '" + path.string() + "'");
}

void fsync_path(const fs::path& path, int flags) {
  const int fd = ::open(path.c_str(), flags);
  if (fd < 0) fail("cannot open for fsync", path);
  const int status = ::fsync(fd);
  ::close(fd);
  if (status != 0) fail("fsync failed for", path);
}

const char kTempSuffix[] = ".tmp";

}  // namespace

std::string content_id(std::string_view bytes) {
  unsigned char digest[EVP_MAX_MD_SIZE];
  unsigned int length = 0;
  if (EVP_Digest(bytes.data(), bytes.size(), digest, &length, EVP_sha256(), nullptr) != 1)
    throw std::runtime_error("SHA-256 failed");
  static const char hex[] = "0123456789abcdef";
  std::string id;
  for (int i = 0; i < 16; ++i) {
    id += hex[digest[i] >> 4];
    id += hex[digest[i] & 15];
  }
  return id;
}

bool is_valid_id(std::string_view id) {
  return id.size() == 32 &&
         std::all_of(id.begin(), id.end(), [](char c) { return (c >= '0' && c <= '9') || (c >= 'a' && c <= 'f'); });
}

MeshStore::MeshStore(fs::path data_dir)
    : data_dir_(std::move(data_dir)),
      meshes_dir_(data_dir_ / "meshes"),
      spectra_dir_(data_dir_ / "spectra") {
  std::error_code ec;
  for (const fs::path& dir : {meshes_dir_, spectra_dir_}) {
    fs::create_directories(dir, ec);
    if (ec) fail("cannot create data folder", dir);
  }
  std::vector<std::pair<double, StoredMesh>> found;
  for (const fs::path& dir : {meshes_dir_, spectra_dir_}) {
    for (const auto& entry : fs::directory_iterator(dir)) {
      const fs::path& path = entry.path();
      if (path.extension() == kTempSuffix) fs::remove(path, ec);  // a write cut short by a crash
    }
  }
  for (const auto& entry : fs::directory_iterator(meshes_dir_)) {
    const fs::path& path = entry.path();
    if (path.extension() != ".json") continue;
    const std::string id = path.stem().string();
    if (!is_valid_id(id)) continue;
    if (!fs::exists(mesh_path(id, ".mesh"))) {
      fs::remove(path, ec);  // the upload died between its two files: never acknowledged
      continue;
    }
    try {
      const nlohmann::json meta = nlohmann::json::parse(read_file_bytes(path.string()));
      StoredMesh mesh{id, meta.at("name"), meta.at("format"), meta.at("bytes"), meta.at("report")};
      found.emplace_back(meta.value("created", 0.0), std::move(mesh));
    } catch (const std::exception& e) {
      std::fprintf(stderr, "lapmesh serve: skipping %s: %s\n", path.c_str(), e.what());
    }
  }
  std::sort(found.begin(), found.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  for (auto& [created, mesh] : found) index_.push_back(std::move(mesh));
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
  for (const auto& entry : fs::directory_iterator(spectra_dir_, ec))
    if (entry.path().filename().string().rfind(id + ".", 0) == 0) fs::remove(entry.path(), ec);
}

fs::path MeshStore::temporary_name(const fs::path& final_path) {
  std::lock_guard lock(mutex_);
  return fs::path(final_path.string() + "." + std::to_string(::getpid()) + "-" +
                  std::to_string(++temp_counter_) + kTempSuffix);
}

void MeshStore::commit(const fs::path& tmp, const fs::path& final_path) {
  fsync_path(tmp, O_RDONLY);
  std::error_code ec;
  fs::rename(tmp, final_path, ec);
  if (ec) {
    fs::remove(tmp, ec);
    fail("cannot rename into", final_path);
  }
  fsync_path(final_path.parent_path(), O_RDONLY | O_DIRECTORY);
}

void MeshStore::write_bytes(const fs::path& final_path, std::string_view bytes) {
  write_file(final_path, [&](const fs::path& tmp) {
    std::ofstream out(tmp, std::ios::binary);
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    out.close();
    if (!out) fail("cannot write", tmp);
  });
}

std::pair<StoredMesh, bool> MeshStore::put(const StoredMesh& meta, std::string_view bytes) {
  // One upload or delete at a time keeps "exists" and "written" in step; they are rare next to
  // reads, which take no part in this lock.
  std::lock_guard change_lock(changing_);
  if (auto stored = find(meta.id)) return {std::move(*stored), false};
  const double created =
      std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
  const nlohmann::json sidecar = {{"name", meta.name},     {"format", meta.format},
                                  {"bytes", meta.bytes},   {"report", meta.report},
                                  {"created", created}};
  // Sidecar first: the .mesh file's appearance is the commit point.
  write_bytes(mesh_path(meta.id, ".json"), sidecar.dump());
  write_bytes(mesh_path(meta.id, ".mesh"), bytes);
  std::lock_guard lock(mutex_);
  index_.push_back(meta);
  return {meta, true};
}

std::optional<StoredMesh> MeshStore::find(const std::string& id) const {
  std::lock_guard lock(mutex_);
  for (const StoredMesh& mesh : index_)
    if (mesh.id == id) return mesh;
  return std::nullopt;
}

std::vector<StoredMesh> MeshStore::list() const {
  std::lock_guard lock(mutex_);
  return index_;
}

std::optional<std::string> MeshStore::read_bytes(const std::string& id) const {
  // Unlocked on the usual path: a file being deleted stays readable once open. One that cannot
  // be opened is looked at again with uploads and deletes held off: deleted (no longer indexed),
  // re-uploaded meanwhile, or the server's problem.
  const fs::path path = mesh_path(id, ".mesh");
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    std::lock_guard change_lock(changing_);
    if (!find(id)) return std::nullopt;
    in.open(path, std::ios::binary);
    if (!in) fail("cannot open the stored mesh", path);
  }
  std::ostringstream bytes;
  bytes << in.rdbuf();
  if (in.bad()) fail("cannot read the stored mesh", path);
  return std::move(bytes).str();
}

bool MeshStore::remove(const std::string& id) {
  std::lock_guard change_lock(changing_);
  {
    std::lock_guard lock(mutex_);
    auto it = std::find_if(index_.begin(), index_.end(), [&](const StoredMesh& m) { return m.id == id; });
    if (it == index_.end()) return false;
    index_.erase(it);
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
