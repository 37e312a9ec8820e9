#include "lapmesh/io/read_mesh.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <fstream>
#include <new>
#include <optional>
#include <sstream>

#include "io/formats_internal.h"
#include "lapmesh/error.h"
#include "platform/memory.h"

namespace lapmesh {
namespace {

// Checks every reader's result the same way, so each format reports the same problems alike.
void validate(const Mesh& mesh, MeshFormat format) {
  const std::string what = to_string(format);
  if (mesh.vertex_count() == 0) throw InputError(what + ": the file contains no vertices");
  if (mesh.face_count() == 0)
    throw InputError(what + ": the file contains no faces (" + std::to_string(mesh.vertex_count()) +
                     " vertices but no triangles)");
  // Whole-array checks first (one pass each); the element loops below only name the culprit.
  const bool finite = mesh.positions.allFinite();
  const bool in_range =
      mesh.triangles.minCoeff() >= 0 && mesh.triangles.maxCoeff() < mesh.vertex_count();
  if (finite && in_range) return;
  for (int v = 0; v < mesh.vertex_count(); ++v)
    for (int k = 0; k < 3; ++k)
      if (!std::isfinite(mesh.positions(v, k)))
        throw InputError(what + ": vertex " + std::to_string(v) + " has a non-finite coordinate (" +
                         std::to_string(mesh.positions(v, k)) + ")");
  for (int f = 0; f < mesh.face_count(); ++f)
    for (int k = 0; k < 3; ++k) {
      const int index = mesh.triangles(f, k);
      if (index < 0 || index >= mesh.vertex_count())
        throw InputError(what + ": face " + std::to_string(f) + " has vertex index " +
                         std::to_string(index) + " out of range (" +
                         std::to_string(mesh.vertex_count()) + " vertices)");
    }
}

}  // namespace

Mesh read_mesh(std::string_view bytes, std::string_view file_name) {
  const MeshFormat format = detect_format(bytes, file_name);
  Mesh mesh;
  switch (format) {
    case MeshFormat::obj:
      mesh = io::read_obj(bytes);
      break;
    case MeshFormat::off:
      mesh = io::read_off(bytes);
      break;
    case MeshFormat::ply:
      mesh = io::read_ply(bytes);
      break;
    case MeshFormat::stl:
      mesh = io::read_stl(bytes);
      break;
    case MeshFormat::gltf:
      mesh = io::read_gltf(bytes, false);
      break;
    case MeshFormat::glb:
      mesh = io::read_gltf(bytes, true);
      break;
    case MeshFormat::drc:
      mesh = io::decode_draco(bytes);
      break;
  }
  validate(mesh, format);
  return mesh;
}

namespace {

// A regular, non-empty file in one read of its size into the memory make(size) returns: true.
// False, nothing read, for anything else (a pipe, a device, a file that cannot be opened), which
// the caller reads through a stream.
template <class Make>
bool read_regular_file(const std::string& path, Make make) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return false;
  struct stat info;
  if (::fstat(fd, &info) != 0 || !S_ISREG(info.st_mode) || info.st_size <= 0) {
    ::close(fd);
    return false;
  }
  const auto size = static_cast<std::size_t>(info.st_size);
  char* const data = make(size);
  std::size_t done = 0;
  while (done < size) {
    const ssize_t got = ::read(fd, data + done, size - done);
    if (got < 0 && errno == EINTR) continue;
    if (got <= 0) break;
    done += static_cast<std::size_t>(got);
  }
  ::close(fd);
  if (done != size) throw InputError("cannot read '" + path + "'");
  return true;
}

}  // namespace

std::string read_file_bytes(const std::string& path) {
  std::string bytes;
  if (read_regular_file(path, [&](std::size_t size) {
        bytes.resize(size);
        return bytes.data();
      }))
    return bytes;
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError("cannot open '" + path + "'");
  std::ostringstream buffer;
  buffer << in.rdbuf();
  if (in.bad()) throw InputError("cannot read '" + path + "'");
  return std::move(buffer).str();
}

namespace io {

// Not read_file_bytes' string: a string of the file's size is cleared before the read overwrites
// it, and its small pages are each a first touch (platform/memory.h); these bytes go straight
// into untouched huge pages.
FileBuffer read_file_buffer(const std::string& path) {
  FileBuffer file;
  if (!read_regular_file(path, [&](std::size_t size) {
        // Whole huge pages: the last one's unused rest is held only while the file is parsed.
        constexpr std::size_t kHugePage = std::size_t{2} << 20;
        file.held.reset(static_cast<char*>(
            whole_huge_pages(size + (kHugePage - size % kHugePage) % kHugePage)));
        if (!file.held) throw std::bad_alloc();
        file.size = size;
        return file.held.get();
      })) {
    file.streamed = read_file_bytes(path);
  }
  return file;
}

}  // namespace io

namespace {

// An OBJ file read by read_obj_file: nothing for another format, anything but a regular file,
// or a file read_obj_file leaves to read_obj (a problem to report by its line, a file cut short).
std::optional<Mesh> read_obj_path(const std::string& path) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return std::nullopt;
  struct Close {
    int fd;
    ~Close() { ::close(fd); }
  } close{fd};
  struct stat info;
  if (::fstat(fd, &info) != 0 || !S_ISREG(info.st_mode) || info.st_size <= 0) return std::nullopt;
  const auto size = static_cast<std::size_t>(info.st_size);
  char start[4096];
  std::size_t got = 0;
  while (got < std::min(size, sizeof start)) {
    const ssize_t n =
        ::pread(fd, start + got, std::min(size, sizeof start) - got, static_cast<off_t>(got));
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return std::nullopt;
    got += static_cast<std::size_t>(n);
  }
  if (!io::starts_as_obj(std::string_view(start, got), size, path)) return std::nullopt;
  std::optional<Mesh> mesh = io::read_obj_file(fd, size);
  if (mesh) validate(*mesh, MeshFormat::obj);
  return mesh;
}

}  // namespace

// The file is read, not mapped: a mapped file that another process cuts short while it is parsed
// kills the reader with SIGBUS (a CLI run, a Python notebook), where a read either has the bytes
// or reports the error. An OBJ file is read a window at a time by each parsing thread: the
// bytes of the whole file would be fresh pages, each cleared by the kernel before the read
// overwrites it, and would leave the cache before they are parsed.
Mesh read_mesh_file(const std::string& path) {
  // A problem with the contents is named with the file; one opening or reading it names it itself.
  const auto parsed = [&](auto parse) {
    try {
      return parse();
    } catch (const InputError& e) {
      throw InputError(path + ": " + e.what());
    }
  };
  if (std::optional<Mesh> mesh = parsed([&] { return read_obj_path(path); }))
    return std::move(*mesh);
  const io::FileBuffer file = io::read_file_buffer(path);
  return parsed([&] { return read_mesh(file.bytes(), path); });
}

}  // namespace lapmesh
