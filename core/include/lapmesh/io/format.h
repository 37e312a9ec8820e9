#pragma once
// Mesh file formats and their detection from content.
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

}  // namespace lapmesh
