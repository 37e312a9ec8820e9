#include "io/glb_container.h"

#include <cstring>

namespace lapmesh::io {
namespace {

constexpr std::size_t kHeaderSize = 12;      // magic, version, total length
constexpr std::size_t kChunkHeaderSize = 8;  // length, type
constexpr std::size_t kJsonStart = kHeaderSize + kChunkHeaderSize;

std::uint32_t read_u32(std::string_view bytes, std::size_t at) {
  std::uint32_t value = 0;
  std::memcpy(&value, bytes.data() + at, 4);
  return value;
}

void append_u32(std::string& out, std::uint32_t value) {
  out.append(reinterpret_cast<const char*>(&value), 4);
}

}  // namespace

GlbChunks split_glb(std::string_view bytes) {
  GlbChunks chunks;
  if (bytes.size() < kJsonStart) return chunks;
  const std::uint32_t json_length = read_u32(bytes, kHeaderSize);
  chunks.json = bytes.substr(kJsonStart, json_length);
  chunks.complete = json_length <= bytes.size() - kJsonStart;
  const std::size_t rest = kJsonStart + (static_cast<std::size_t>(json_length) + 3) / 4 * 4;
  if (chunks.complete && rest < bytes.size()) chunks.rest = bytes.substr(rest);
  return chunks;
}

std::string join_glb(std::string_view original, std::string_view json, std::string_view rest) {
  std::string padded(json);
  padded.resize((padded.size() + 3) / 4 * 4, ' ');
  std::string out(original.substr(0, kHeaderSize));
  append_u32(out, static_cast<std::uint32_t>(padded.size()));
  out.append(original.substr(kHeaderSize + 4, 4));  // chunk type "JSON"
  out += padded;
  out.append(rest);
  const std::uint32_t total = static_cast<std::uint32_t>(out.size());
  std::memcpy(out.data() + 8, &total, 4);
  return out;
}

}  // namespace lapmesh::io
