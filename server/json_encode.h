#pragma once
// JSON shapes shared by the CLI's --json output and the HTTP API.
#include <nlohmann/json.hpp>

#include "core/report.h"

namespace lapmesh {

nlohmann::json to_json(const MeshReport& report);

}  // namespace lapmesh
