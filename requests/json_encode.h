#pragma once
// JSON shapes shared by the CLI's --json output and the HTTP API.
#include <string>
#include <string_view>

#include <nlohmann/json.hpp>

#include "lapmesh/report.h"

namespace lapmesh {

nlohmann::json to_json(const MeshReport& report);

// `text` with every byte that is not printable UTF-8 written as \xNN: invalid or overlong
// sequences, surrogates, C0 and C1 control characters and DEL. Messages quote client and file
// bytes (a path, a token the reader did not understand); after this they are always valid JSON
// strings and cannot drive a terminal.
std::string printable_utf8(std::string_view text);

}  // namespace lapmesh
