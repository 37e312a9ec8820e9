#include "server/request_fields.h"

#include <cmath>

#include "lapmesh/error.h"
#include "server/api_error.h"

namespace lapmesh::server {
namespace {

using nlohmann::json;

[[noreturn]] void invalid(const char* name, const char* expected) {
  throw ApiError(422, "invalid_parameter", std::string("\"") + name + "\" must be " + expected);
}

bool is_finite_number(const json& value) {
  return value.is_number() && std::isfinite(value.get<double>());
}

}  // namespace

void reject_unknown_fields(const json& object, const std::set<std::string>& known) {
  for (const auto& [key, value] : object.items())
    if (!known.count(key))
      throw ApiError(422, "invalid_parameter", "unknown field \"" + key + "\"");
}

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

std::string string_field(const json& body, const char* name, const char* fallback) {
  if (!body.contains(name)) return fallback;
  if (!body[name].is_string()) invalid(name, "a string");
  return body[name];
}

std::optional<int> int_field(const json& body, const char* name) {
  if (!body.contains(name)) return std::nullopt;
  const json& value = body[name];
  if (!value.is_number_integer() || value.get<long long>() != value.get<int>())
    invalid(name, "an integer");
  return value.get<int>();
}

std::optional<double> number_field(const json& body, const char* name) {
  if (!body.contains(name)) return std::nullopt;
  if (!is_finite_number(body[name])) invalid(name, "a finite number");
  return body[name].get<double>();
}

std::optional<std::vector<int>> int_array_field(const json& body, const char* name) {
  if (!body.contains(name)) return std::nullopt;
  const json& value = body[name];
  if (!value.is_array()) invalid(name, "an array of integers");
  std::vector<int> out;
  for (const json& item : value) {
    if (!item.is_number_integer() || item.get<long long>() != item.get<int>())
      invalid(name, "an array of integers");
    out.push_back(item.get<int>());
  }
  return out;
}

std::optional<std::vector<double>> number_array_field(const json& body, const char* name) {
  if (!body.contains(name)) return std::nullopt;
  const json& value = body[name];
  if (!value.is_array()) invalid(name, "an array of numbers");
  std::vector<double> out;
  for (const json& item : value) {
    if (!is_finite_number(item)) invalid(name, "an array of finite numbers");
    out.push_back(item.get<double>());
  }
  return out;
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
