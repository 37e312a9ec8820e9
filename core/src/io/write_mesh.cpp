#include "lapmesh/io/write_mesh.h"

#include <fstream>

#include "io/formats_internal.h"
#include "lapmesh/error.h"

namespace lapmesh {

std::string write_mesh(const Mesh& mesh, MeshFormat format, const WriteOptions& options) {
  if (options.draco && format != MeshFormat::glb)
    throw ParameterError(std::string("Draco compression applies to GLB output only, not ") +
                         to_string(format));
  switch (format) {
    case MeshFormat::obj:
      return io::write_obj(mesh);
    case MeshFormat::off:
      return io::write_off(mesh);
    case MeshFormat::ply:
      return io::write_ply(mesh);
    case MeshFormat::stl:
      return io::write_stl(mesh);
    case MeshFormat::glb:
      return io::write_glb(mesh, options);
    case MeshFormat::drc:
      return io::encode_draco(mesh, mesh.normals, options.position_bits, nullptr);
    case MeshFormat::gltf:
      throw ParameterError("writing glTF JSON is not supported: write .glb (binary glTF) instead");
  }
  throw ParameterError("unknown output format");
}

void write_file_bytes(const std::string& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary);
  if (!out) throw IoError("cannot open '" + path + "' for writing");
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  out.close();  // a full disk often shows only when the buffer is flushed
  if (!out) throw IoError("failed writing '" + path + "'");
}

void write_mesh_file(const Mesh& mesh, const std::string& path, const WriteOptions& options) {
  write_file_bytes(path, write_mesh(mesh, format_from_extension(path), options));
}

}  // namespace lapmesh
