#pragma once
// Reading typed fields from request JSON, each failure an ApiError naming the field
// (400 for a body that is not a JSON object, 422 for a field of the wrong type or range).
#include <optional>
#include <set>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "lapmesh/laplacian.h"
#include "lapmesh/mass.h"

namespace lapmesh::server {

nlohmann::json parse_body_object(const std::string& body);

// 422 naming the first field of the object that is not among `known` (a misspelt or misplaced
// parameter is never ignored).
void reject_unknown_fields(const nlohmann::json& object, const std::set<std::string>& known);

std::string string_field(const nlohmann::json& body, const char* name, const char* fallback);
std::optional<int> int_field(const nlohmann::json& body, const char* name);
std::optional<double> number_field(const nlohmann::json& body, const char* name);
std::optional<std::vector<int>> int_array_field(const nlohmann::json& body, const char* name);
std::optional<std::vector<double>> number_array_field(const nlohmann::json& body, const char* name);

// Enumerations by name (422 for an unknown one).
LaplacianKind laplacian_kind(const std::string& name);
MassKind mass_kind(const std::string& name);

}  // namespace lapmesh::server
