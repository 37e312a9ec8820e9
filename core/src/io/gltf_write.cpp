// glTF 2.0 writing (GLB): the mesh alone, or the mesh's positions in its input's layout.
#include <cfloat>
#include <cmath>
#include <limits>
#include <vector>

#include "io/formats_internal.h"
#include "io/gltf_internal.h"
#include "lapmesh/error.h"
#include "lapmesh/io/layout.h"
#include "lapmesh/normals.h"

namespace lapmesh::io {
namespace {

std::vector<float> to_float(const Eigen::MatrixX3d& values) {
  std::vector<float> out(static_cast<size_t>(values.size()));
  for (Eigen::Index v = 0; v < values.rows(); ++v)
    for (int k = 0; k < 3; ++k)
      out[static_cast<size_t>(v) * 3 + k] = static_cast<float>(values(v, k));
  return out;
}

// The mesh's own normals where they are usable unit vectors, computed ones elsewhere; rounded
// to float32 and renormalised so that viewers and the validator see unit length.
Eigen::MatrixX3d normals_to_write(const Mesh& mesh) {
  Eigen::MatrixX3d normals = vertex_normals(mesh.positions, mesh.triangles);
  if (mesh.normals.rows() == mesh.vertex_count())
    for (int v = 0; v < mesh.vertex_count(); ++v) {
      const double length = mesh.normals.row(v).norm();
      if (std::isfinite(length) && length > 1e-12) normals.row(v) = mesh.normals.row(v) / length;
    }
  return normals;
}

// The layout GLB (lapmesh/io/layout.h) with each layout vertex moved to the position of its mesh
// vertex (ids: layout vertex -> mesh vertex, -1 keeps the position as read), normals recomputed
// from the layout's own triangles (so flat-shaded input stays flat-shaded), and _WELDED_ID: the
// mesh vertex of every layout vertex (welded_id_pairs), which a viewer needs to put per-vertex
// results (float32 per mesh vertex) onto the vertices it draws. With options.draco, every
// primitive but _WELDED_ID is then Draco-compressed (compress_with_draco).
std::string write_glb_in_layout(const Mesh& mesh, const Eigen::VectorXi& ids,
                                const WriteOptions& options) {
  tinygltf::Model model;
  std::vector<std::string> images;
  load_gltf_model(mesh.layout->glb, true, "layout", model, images);
  if (model.meshes.size() != 1 || model.buffers.size() != 1)
    throw ParameterError("GLB: the stored layout is damaged");
  Eigen::Index base = 0;
  for (tinygltf::Primitive& primitive : model.meshes[0].primitives) {
    tinygltf::Accessor& accessor = model.accessors.at(primitive.attributes.at("POSITION"));
    const tinygltf::BufferView& view = model.bufferViews.at(accessor.bufferView);
    auto* data = reinterpret_cast<float*>(model.buffers[0].data.data() + view.byteOffset +
                                          accessor.byteOffset);
    const Eigen::Index n = static_cast<Eigen::Index>(accessor.count);
    if (base + n > ids.size()) throw ParameterError("GLB: the stored layout is damaged");
    Eigen::MatrixX3d positions(n, 3);
    for (Eigen::Index v = 0; v < n; ++v) {
      const int id = ids[base + v];
      for (int k = 0; k < 3; ++k) {
        if (id >= 0) data[3 * v + k] = static_cast<float>(mesh.positions(id, k));
        positions(v, k) = data[3 * v + k];
      }
    }
    for (int k = 0; k < 3; ++k) {
      accessor.minValues[k] = positions.col(k).minCoeff();
      accessor.maxValues[k] = positions.col(k).maxCoeff();
    }
    const tinygltf::Accessor& index_accessor = model.accessors.at(primitive.indices);
    const tinygltf::BufferView& index_view = model.bufferViews.at(index_accessor.bufferView);
    const auto* indices = reinterpret_cast<const uint32_t*>(
        model.buffers[0].data.data() + index_view.byteOffset + index_accessor.byteOffset);
    Eigen::MatrixX3i triangles(static_cast<Eigen::Index>(index_accessor.count / 3), 3);
    for (Eigen::Index f = 0; f < triangles.rows(); ++f)
      for (int k = 0; k < 3; ++k) triangles(f, k) = static_cast<int>(indices[3 * f + k]);
    const std::vector<float> normals = to_float(vertex_normals(positions, triangles));
    primitive.attributes["NORMAL"] = append_accessor(
        model, append_view(model, normals.data(), normals.size() * 4, TINYGLTF_TARGET_ARRAY_BUFFER),
        TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC3, static_cast<size_t>(n));
    const std::vector<uint16_t> welded = welded_id_pairs(ids.segment(base, n));
    primitive.attributes["_WELDED_ID"] = append_accessor(
        model, append_view(model, welded.data(), welded.size() * 2, TINYGLTF_TARGET_ARRAY_BUFFER),
        TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT, TINYGLTF_TYPE_VEC2, static_cast<size_t>(n));
    base += n;
  }
  if (options.draco) compress_with_draco(model, options.position_bits);
  model.buffers[0].data.resize((model.buffers[0].data.size() + 3) / 4 * 4, 0);
  return write_model(model);
}

}  // namespace

std::string write_glb(const Mesh& mesh, const WriteOptions& options) {
  if (mesh.vertex_count() == 0 || mesh.face_count() == 0)
    throw ParameterError("GLB: cannot write a mesh without vertices or faces");
  for (Eigen::Index v = 0; v < mesh.positions.rows(); ++v)
    for (int k = 0; k < 3; ++k)
      if (!(std::abs(mesh.positions(v, k)) <= FLT_MAX))
        throw ParameterError("GLB: vertex " + std::to_string(v) + " has coordinate " +
                             std::to_string(mesh.positions(v, k)) + " outside float32's range");
  if (mesh.layout && !mesh.layout->glb.empty()) {
    const Eigen::VectorXi ids = layout_vertex_ids(mesh);
    if (ids.size() > 0) return write_glb_in_layout(mesh, ids, options);
  }
  const Eigen::MatrixX3d normals = normals_to_write(mesh);
  const bool colored = mesh.colors.rows() == mesh.vertex_count();
  Eigen::MatrixX3d colors;
  if (colored) colors = mesh.colors.cwiseMax(0.0).cwiseMin(1.0);

  GlbBuilder glb;
  const size_t n = static_cast<size_t>(mesh.vertex_count());
  const std::vector<float> positions = to_float(mesh.positions);
  std::vector<double> min(3, std::numeric_limits<double>::infinity());
  std::vector<double> max(3, -std::numeric_limits<double>::infinity());
  tinygltf::Primitive primitive;

  if (options.draco) {
    DracoAttributeIds ids;
    Mesh quantised_source = mesh;
    quantised_source.colors = colors;
    const std::string payload =
        encode_draco(quantised_source, normals, options.position_bits, &ids);
    // min/max must describe the decoded (quantised) positions.
    const Mesh decoded = decode_draco(payload, ids);
    for (Eigen::Index v = 0; v < decoded.positions.rows(); ++v)
      for (int k = 0; k < 3; ++k) {
        const double value = static_cast<float>(decoded.positions(v, k));
        min[k] = std::min(min[k], value);
        max[k] = std::max(max[k], value);
      }
    const int view = glb.add_view(payload.data(), payload.size(), 0);
    const size_t points = static_cast<size_t>(decoded.positions.rows());
    tinygltf::Value::Object attribute_ids;
    primitive.attributes["POSITION"] =
        glb.add_accessor(-1, TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC3, points, min, max);
    attribute_ids["POSITION"] = tinygltf::Value(ids.position);
    primitive.attributes["NORMAL"] =
        glb.add_accessor(-1, TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC3, points);
    attribute_ids["NORMAL"] = tinygltf::Value(ids.normal);
    if (colored) {
      primitive.attributes["COLOR_0"] =
          glb.add_accessor(-1, TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC3, points);
      attribute_ids["COLOR_0"] = tinygltf::Value(ids.color);
    }
    primitive.indices =
        glb.add_accessor(-1, TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT, TINYGLTF_TYPE_SCALAR,
                         static_cast<size_t>(decoded.triangles.size()));
    tinygltf::Value::Object extension;
    extension["bufferView"] = tinygltf::Value(view);
    extension["attributes"] = tinygltf::Value(attribute_ids);
    primitive.extensions[kDracoExtension] = tinygltf::Value(extension);
    glb.model().extensionsUsed.push_back(kDracoExtension);
    glb.model().extensionsRequired.push_back(kDracoExtension);
    return glb.finish({std::move(primitive)});
  }

  for (size_t v = 0; v < n; ++v)
    for (int k = 0; k < 3; ++k) {
      min[k] = std::min(min[k], static_cast<double>(positions[v * 3 + k]));
      max[k] = std::max(max[k], static_cast<double>(positions[v * 3 + k]));
    }
  const std::vector<float> normal_values = to_float(normals);
  std::vector<uint32_t> indices(static_cast<size_t>(mesh.triangles.size()));
  for (int f = 0; f < mesh.face_count(); ++f)
    for (int k = 0; k < 3; ++k)
      indices[static_cast<size_t>(f) * 3 + k] = static_cast<uint32_t>(mesh.triangles(f, k));
  primitive.attributes["POSITION"] = glb.add_accessor(
      glb.add_view(positions.data(), positions.size() * 4, TINYGLTF_TARGET_ARRAY_BUFFER),
      TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC3, n, min, max);
  primitive.attributes["NORMAL"] = glb.add_accessor(
      glb.add_view(normal_values.data(), normal_values.size() * 4, TINYGLTF_TARGET_ARRAY_BUFFER),
      TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC3, n);
  if (colored) {
    const std::vector<float> color_values = to_float(colors);
    primitive.attributes["COLOR_0"] = glb.add_accessor(
        glb.add_view(color_values.data(), color_values.size() * 4, TINYGLTF_TARGET_ARRAY_BUFFER),
        TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC3, n);
  }
  primitive.indices = glb.add_accessor(
      glb.add_view(indices.data(), indices.size() * 4, TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER),
      TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT, TINYGLTF_TYPE_SCALAR, indices.size());
  return glb.finish({std::move(primitive)});
}

}  // namespace lapmesh::io
