#include "lapmesh/io/read_mesh.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <fstream>
#include <sstream>

#include "io/formats_internal.h"
#include "lapmesh/error.h"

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

std::string read_file_bytes(const std::string& path) {
  // A regular file in one read into a string of its size; anything else (a pipe, a device)
  // through a stream.
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  struct stat info;
  if (fd >= 0 && ::fstat(fd, &info) == 0 && S_ISREG(info.st_mode) && info.st_size > 0) {
    std::string bytes(static_cast<std::size_t>(info.st_size), '\0');
    std::size_t done = 0;
    while (done < bytes.size()) {
      const ssize_t got = ::read(fd, bytes.data() + done, bytes.size() - done);
      if (got < 0 && errno == EINTR) continue;
      if (got <= 0) break;
      done += static_cast<std::size_t>(got);
    }
    ::close(fd);
    if (done != bytes.size()) throw InputError("cannot read '" + path + "'");
    return bytes;
  }
  if (fd >= 0) ::close(fd);
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError("cannot open '" + path + "'");
  std::ostringstream buffer;
  buffer << in.rdbuf();
  if (in.bad()) throw InputError("cannot read '" + path + "'");
  return std::move(buffer).str();
}

// The file is read, not mapped: a mapped file that another process cuts short while it is parsed
// kills the reader with SIGBUS (a CLI run, a Python notebook), where a read either has the bytes
// or reports the error.
Mesh read_mesh_file(const std::string& path) {
  const std::string bytes = read_file_bytes(path);
  try {
    return read_mesh(bytes, path);
  } catch (const InputError& e) {
    throw InputError(path + ": " + e.what());
  }
}

}  // namespace lapmesh
