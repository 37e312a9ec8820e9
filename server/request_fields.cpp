#include "server/request_fields.h"

#include "lapmesh/error.h"
#include "server/api_error.h"

namespace lapmesh::server {

using nlohmann::json;

json parse_body_object(const std::string& body) {
  json parsed;
  try {
    parsed = json::parse(body);
  } catch (const json::parse_error& e) {
    throw ApiError(400, "invalid_json", std::string("the body is not valid JSON: ") + e.what());
  }
  if (!parsed.is_object()) throw ApiError(400, "invalid_json", "the body must be a JSON object");
  return parsed;
}

LaplacianKind laplacian_kind(const std::string& name) {
  try {
    return parse_laplacian_kind(name);
  } catch (const ParameterError& e) {
    throw ApiError(422, "invalid_parameter", e.what());
  }
}

MassKind mass_kind(const std::string& name) {
  try {
    return parse_mass_kind(name);
  } catch (const ParameterError& e) {
    throw ApiError(422, "invalid_parameter", e.what());
  }
}

}  // namespace lapmesh::server
