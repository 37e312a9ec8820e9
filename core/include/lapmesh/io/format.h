#pragma once
// Mesh file formats and their detection from content.
#include <cstdint>
#include <optional>
#include <string_view>

namespace lapmesh {

enum class MeshFormat { obj, off, ply, stl, gltf, glb, drc };

// Detects the format from the bytes (magic numbers and headers); the file name's extension only
// breaks ties that the content cannot (an ASCII STL and an OBJ both being plain text, say).
// Throws InputError when the bytes are empty or match no supported format.
MeshFormat detect_format(std::string_view bytes, std::string_view file_name = {});

// The format a file name's extension asks for (for writing); throws ParameterError if unknown.
MeshFormat format_from_extension(std::string_view file_name);

// The format's file extension, without the dot: "obj", ..., "glb", "drc".
const char* extension(MeshFormat format);

const char* to_string(MeshFormat format);

// The faces a file declares, read without parsing it, so that a limit can refuse a file before
// its parse costs many times its size: binary STL's triangle count (when the file's size agrees
// with it), OBJ's triangles (corners - 2 per f line, as the reader fan-triangulates them),
// OFF's and PLY's header counts, and glTF/GLB's triangles of the default scene flattened as the
// reader flattens it (a mesh named by many nodes counts once per node). Exact for STL, OBJ and
// glTF/GLB; for OFF and PLY a lower bound (a header counts polygons, each one triangle or more).
// nullopt where nothing is declared cheaply (ASCII STL and Draco) or the header is malformed
// (the reader then says what is wrong).
std::optional<std::uint64_t> declared_face_count(std::string_view bytes, MeshFormat format);

// The vertices a glTF/GLB's default scene declares before cleaning, flattened as above: a few
// nodes naming one large mesh declare far more than the file holds. nullopt for other formats
// (their vertices cost bytes of the file each) and for JSON that is not readable.
std::optional<std::uint64_t> declared_vertex_count(std::string_view bytes, MeshFormat format);

}  // namespace lapmesh
