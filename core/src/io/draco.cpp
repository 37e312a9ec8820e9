// Draco compression: .drc files and the payload of GLB's KHR_draco_mesh_compression.
#include <draco/compression/decode.h>
#include <draco/compression/encode.h>
#include <draco/mesh/mesh.h>

#include <string>
#include <vector>

#include "io/formats_internal.h"
#include "lapmesh/error.h"

namespace lapmesh::io {
namespace {

// A float attribute of `components` values per point (row-major, one row per point).
int add_float_attribute(draco::Mesh& target, draco::GeometryAttribute::Type type, int components,
                        const float* values) {
  draco::GeometryAttribute attribute;
  attribute.Init(type, nullptr, static_cast<uint8_t>(components), draco::DT_FLOAT32, false,
                 static_cast<int64_t>(sizeof(float)) * components, 0);
  const int id = target.AddAttribute(attribute, true, target.num_points());
  draco::PointAttribute* stored = target.attribute(id);
  for (unsigned v = 0; v < target.num_points(); ++v)
    stored->SetAttributeValue(draco::AttributeValueIndex(v),
                              values + static_cast<size_t>(v) * components);
  return static_cast<int>(stored->unique_id());
}

int add_float_attribute(draco::Mesh& target, draco::GeometryAttribute::Type type,
                        const Eigen::MatrixX3d& values) {
  const Eigen::Matrix<float, Eigen::Dynamic, 3, Eigen::RowMajor> rows = values.cast<float>();
  return add_float_attribute(target, type, 3, rows.data());
}

// Values of one attribute per point, `components` each; integer colours not flagged as
// normalised are scaled to [0, 1] by their type's range, as glTF and PLY mean them.
std::vector<double> attribute_values(const draco::Mesh& source,
                                     const draco::PointAttribute& attribute, int components,
                                     const std::string& what) {
  double scale = 1.0;
  if (attribute.attribute_type() == draco::GeometryAttribute::COLOR && !attribute.normalized()) {
    if (attribute.data_type() == draco::DT_UINT8) scale = 1.0 / 255.0;
    if (attribute.data_type() == draco::DT_UINT16) scale = 1.0 / 65535.0;
  }
  std::vector<double> values(static_cast<size_t>(source.num_points()) * components);
  for (draco::PointIndex p(0); p < source.num_points(); ++p) {
    double* value = values.data() + static_cast<size_t>(p.value()) * components;
    if (!attribute.ConvertValue<double>(attribute.mapped_index(p), static_cast<int8_t>(components),
                                        value))
      throw InputError("Draco: cannot read the " + what + " attribute");
    for (int k = 0; k < components; ++k) value[k] *= scale;
  }
  return values;
}

// The three-component attributes lapmesh keeps per vertex (position, normal, colour).
Eigen::MatrixX3d read_attribute(const draco::Mesh& source, const draco::PointAttribute& attribute,
                                const char* what) {
  if (attribute.num_components() < 3)
    throw InputError(std::string("Draco: the ") + what + " attribute has " +
                     std::to_string(attribute.num_components()) + " components, expected 3");
  std::vector<double> values = attribute_values(source, attribute, 3, what);
  return Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>>(
      values.data(), source.num_points(), 3);
}

const draco::PointAttribute* find_attribute(const draco::Mesh& source, int unique_id,
                                            draco::GeometryAttribute::Type type) {
  return unique_id >= 0 ? source.GetAttributeByUniqueId(static_cast<uint32_t>(unique_id))
                        : source.GetNamedAttribute(type);
}

}  // namespace

std::string encode_draco(const Mesh& mesh, const Eigen::MatrixX3d& normals, int position_bits,
                         DracoAttributeIds* ids, std::vector<VertexAttribute>* attributes) {
  if (position_bits < 1 || position_bits > 30)
    throw ParameterError("Draco position quantisation must be 1..30 bits, got " +
                         std::to_string(position_bits));
  draco::Mesh target;
  target.set_num_points(static_cast<unsigned>(mesh.vertex_count()));
  DracoAttributeIds written;
  written.position =
      add_float_attribute(target, draco::GeometryAttribute::POSITION, mesh.positions);
  if (normals.rows() == mesh.vertex_count())
    written.normal = add_float_attribute(target, draco::GeometryAttribute::NORMAL, normals);
  if (mesh.colors.rows() == mesh.vertex_count())
    written.color = add_float_attribute(target, draco::GeometryAttribute::COLOR, mesh.colors);
  if (attributes)
    for (VertexAttribute& extra : *attributes) {
      if (extra.values.size() != static_cast<size_t>(mesh.vertex_count()) * extra.components)
        throw ParameterError("Draco: " + extra.name + " needs one value per vertex");
      extra.id = add_float_attribute(target,
                                     extra.name.rfind("TEXCOORD_", 0) == 0
                                         ? draco::GeometryAttribute::TEX_COORD
                                         : draco::GeometryAttribute::COLOR,
                                     extra.components, extra.values.data());
    }
  target.SetNumFaces(static_cast<size_t>(mesh.face_count()));
  for (int f = 0; f < mesh.face_count(); ++f)
    target.SetFace(draco::FaceIndex(static_cast<unsigned>(f)),
                   {draco::PointIndex(static_cast<unsigned>(mesh.triangles(f, 0))),
                    draco::PointIndex(static_cast<unsigned>(mesh.triangles(f, 1))),
                    draco::PointIndex(static_cast<unsigned>(mesh.triangles(f, 2)))});

  draco::Encoder encoder;
  // Sequential connectivity keeps vertex and face order, so vertex ids in a Draco answer are the
  // same as in the uncompressed mesh (edgebreaker would renumber them).
  encoder.SetEncodingMethod(draco::MESH_SEQUENTIAL_ENCODING);
  encoder.SetAttributeQuantization(draco::GeometryAttribute::POSITION, position_bits);
  encoder.SetAttributeQuantization(draco::GeometryAttribute::NORMAL, 10);
  encoder.SetAttributeQuantization(draco::GeometryAttribute::COLOR, 8);
  encoder.SetAttributeQuantization(draco::GeometryAttribute::TEX_COORD, kDracoTexcoordBits);
  draco::EncoderBuffer buffer;
  const draco::Status status = encoder.EncodeMeshToBuffer(target, &buffer);
  if (!status.ok())
    throw ParameterError(std::string("Draco encoding failed: ") + status.error_msg());
  if (ids) *ids = written;
  return std::string(buffer.data(), buffer.size());
}

Mesh decode_draco(std::string_view bytes, const DracoAttributeIds& ids,
                  std::vector<VertexAttribute>* attributes) {
  draco::DecoderBuffer buffer;
  buffer.Init(bytes.data(), bytes.size());
  draco::Decoder decoder;
  auto decoded = decoder.DecodeMeshFromBuffer(&buffer);
  if (!decoded.ok())
    throw InputError(std::string("Draco: cannot decode: ") + decoded.status().error_msg());
  const draco::Mesh& source = *decoded.value();
  const draco::PointAttribute* position =
      find_attribute(source, ids.position, draco::GeometryAttribute::POSITION);
  if (!position) throw InputError("Draco: the mesh has no position attribute");
  Mesh mesh;
  mesh.positions = read_attribute(source, *position, "position");
  if (const auto* color = find_attribute(source, ids.color, draco::GeometryAttribute::COLOR))
    mesh.colors = read_attribute(source, *color, "colour");
  if (const auto* normal = find_attribute(source, ids.normal, draco::GeometryAttribute::NORMAL))
    mesh.normals = read_attribute(source, *normal, "normal");
  if (attributes)
    for (VertexAttribute& extra : *attributes) {
      const draco::PointAttribute* found =
          extra.id >= 0 ? source.GetAttributeByUniqueId(static_cast<uint32_t>(extra.id)) : nullptr;
      if (!found) throw InputError("Draco: the mesh has no attribute for " + extra.name);
      extra.components = found->num_components();
      const std::vector<double> values =
          attribute_values(source, *found, extra.components, extra.name);
      extra.values.assign(values.begin(), values.end());
    }
  mesh.triangles.resize(source.num_faces(), 3);
  for (draco::FaceIndex f(0); f < source.num_faces(); ++f)
    for (int k = 0; k < 3; ++k) {
      const unsigned point = source.face(f)[k].value();
      if (point >= source.num_points())
        throw InputError("Draco: face " + std::to_string(f.value()) + " has point index " +
                         std::to_string(point) + " out of range (" +
                         std::to_string(source.num_points()) + " points)");
      mesh.triangles(f.value(), k) = static_cast<int>(point);
    }
  return mesh;
}

}  // namespace lapmesh::io
