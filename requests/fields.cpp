#include "requests/fields.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <sstream>

#include "lapmesh/error.h"
#include "lapmesh/io/read_mesh.h"

namespace lapmesh::requests {
namespace {

using nlohmann::json;

[[noreturn]] void invalid(const std::string& label, const char* expected) {
  throw ParameterError(label + " must be " + expected);
}

bool is_finite_number(const json& value) {
  return value.is_number() && std::isfinite(value.get<double>());
}

bool is_int(const json& value) {
  return value.is_number_integer() && value.get<long long>() == value.get<int>();
}

void check_count(const std::string& label, std::size_t count, int max_count) {
  if (count > static_cast<std::size_t>(std::max(max_count, 0)))
    throw ParameterError(label + " has " + std::to_string(count) + " items, more than the " +
                         std::to_string(std::max(max_count, 0)) + " it may have");
}

}  // namespace

// ---- JSON ---------------------------------------------------------------------------------------

JsonFields::JsonFields(const json& object, std::string prefix)
    : object_(object), prefix_(std::move(prefix)) {}

std::string JsonFields::label(std::string_view name) const {
  return "\"" + prefix_ + std::string(name) + "\"";
}

std::string JsonFields::quote(std::string_view value) const {
  return std::string("\"").append(value).append("\"");
}

std::string JsonFields::example(std::string_view name, Shape shape) const {
  switch (shape) {
    case Shape::ids:
      return "ids";
    case Shape::ball:
      return "{\"center\", \"radius\"}";
    case Shape::handles:
      break;
  }
  return label(name) + ": [{\"vertex\": i, \"position\": [x, y, z]}, ...]";
}

const json* JsonFields::value(std::string_view name) const {
  const auto found = object_.find(name);
  return found == object_.end() ? nullptr : &*found;
}

bool JsonFields::has(std::string_view name) const { return value(name) != nullptr; }

bool JsonFields::is_object(std::string_view name) const {
  const json* v = value(name);
  return v && v->is_object();
}

std::optional<std::string> JsonFields::text(std::string_view name) {
  const json* v = value(name);
  if (!v) return std::nullopt;
  if (!v->is_string()) invalid(label(name), "a string");
  return v->get<std::string>();
}

std::optional<bool> JsonFields::flag(std::string_view name) {
  const json* v = value(name);
  if (!v) return std::nullopt;
  if (!v->is_boolean()) invalid(label(name), "true or false");
  return v->get<bool>();
}

std::optional<int> JsonFields::integer(std::string_view name) {
  const json* v = value(name);
  if (!v) return std::nullopt;
  if (!is_int(*v)) invalid(label(name), "an integer");
  return v->get<int>();
}

std::optional<double> JsonFields::number(std::string_view name) {
  const json* v = value(name);
  if (!v) return std::nullopt;
  if (!is_finite_number(*v)) invalid(label(name), "a finite number");
  return v->get<double>();
}

std::optional<std::vector<int>> JsonFields::integers(std::string_view name, int max_count) {
  const json* v = value(name);
  if (!v) return std::nullopt;
  if (!v->is_array()) invalid(label(name), "an array of integers");
  check_count(label(name), v->size(), max_count);
  std::vector<int> out;
  out.reserve(v->size());
  for (const json& item : *v) {
    if (!is_int(item)) invalid(label(name), "an array of integers");
    out.push_back(item.get<int>());
  }
  return out;
}

std::optional<std::vector<double>> JsonFields::numbers(std::string_view name, int max_count) {
  const json* v = value(name);
  if (!v) return std::nullopt;
  if (!v->is_array()) invalid(label(name), "an array of numbers");
  check_count(label(name), v->size(), max_count);
  std::vector<double> out;
  out.reserve(v->size());
  for (const json& item : *v) {
    if (!is_finite_number(item)) invalid(label(name), "an array of finite numbers");
    out.push_back(item.get<double>());
  }
  return out;
}

std::optional<std::vector<Handle>> JsonFields::handles(std::string_view name, int max_count) {
  const json* v = value(name);
  if (!v) return std::nullopt;
  if (!v->is_array()) invalid(label(name), "an array of {\"vertex\": i, \"position\": [x, y, z]}");
  check_count(label(name), v->size(), max_count);
  std::vector<Handle> out;
  for (const json& item : *v) {
    if (!item.is_object()) throw ParameterError("each handle must be an object");
    JsonFields handle(item, prefix_ + std::string(name) + "[].");
    handle.only({"vertex", "position", "region"}, "a handle");
    const auto vertex = handle.integer("vertex");
    const auto position = handle.numbers("position", 3);
    if (!vertex || !position || position->size() != 3)
      throw ParameterError("each handle needs \"vertex\" (an id) and \"position\" ([x, y, z])");
    const double region = handle.number("region").value_or(0.0);
    if (region < 0)
      throw ParameterError(handle.label("region") + " must be a radius >= 0, got " +
                           std::to_string(region));
    out.push_back(
        {*vertex, Eigen::RowVector3d((*position)[0], (*position)[1], (*position)[2]), region});
  }
  return out;
}

std::unique_ptr<Fields> JsonFields::object(std::string_view name) {
  const json* v = value(name);
  if (!v) return nullptr;
  if (!v->is_object()) invalid(label(name), "an object");
  return std::make_unique<JsonFields>(*v, prefix_ + std::string(name) + ".");
}

void JsonFields::only(const std::set<std::string>& request_takes, const std::string& what) const {
  std::set<std::string> takes = request_takes;
  takes.insert(also_takes_.begin(), also_takes_.end());
  for (const auto& [key, value] : object_.items()) {
    if (takes.count(key)) continue;
    std::string fields;
    for (const std::string& field : takes)
      fields += (fields.empty() ? "\"" : ", \"") + field + "\"";
    throw ParameterError("unknown field " + label(key) + " for " + what + " (it takes " + fields +
                         ")");
  }
}

// ---- command line -------------------------------------------------------------------------------

OptionFields::OptionFields(Options& options, std::string prefix)
    : options_(options), prefix_(std::move(prefix)) {}

std::string OptionFields::label(std::string_view name) const {
  std::string label = prefix_ + std::string(name);
  for (char& c : label)
    if (c == '_') c = '-';
  return label;
}

std::string OptionFields::quote(std::string_view value) const {
  return std::string("'").append(value).append("'");
}

std::string OptionFields::example(std::string_view name, Shape shape) const {
  switch (shape) {
    case Shape::ids:
      return "I,J,... or @FILE";
    case Shape::ball:
      return label(name) + "-center V " + label(name) + "-radius R";
    case Shape::handles:
      break;
  }
  return prefix_ + "handle V:X,Y,Z[:R]";
}

bool OptionFields::has(std::string_view name) const { return options_.given(label(name)); }

bool OptionFields::is_object(std::string_view name) const {
  const std::string inner = label(name) + "-";
  // The only object field is the ROI ball; its fields are the ones to look for.
  const bool object = options_.given(inner + "center") || options_.given(inner + "radius");
  // A JSON field is a list or an object; the command line can say both.
  if (object && has(name))
    throw ParameterError("give " + label(name) + " or " + inner + "center with " + inner +
                         "radius, not both");
  return object;
}

std::optional<std::string> OptionFields::text(std::string_view name) {
  return options_.option(label(name));
}

std::optional<int> OptionFields::integer(std::string_view name) {
  const auto value = text(name);
  if (!value) return std::nullopt;
  return parse_int(*value, label(name));
}

std::optional<double> OptionFields::number(std::string_view name) {
  const auto value = text(name);
  if (!value) return std::nullopt;
  return parse_double(*value, label(name));
}

std::optional<std::vector<std::string>> OptionFields::items(std::string_view name, int max_count) {
  const auto value = text(name);
  if (!value) return std::nullopt;
  std::vector<std::string> items;
  if (!value->empty() && value->front() == '@') {
    std::istringstream in(read_file_bytes(value->substr(1)));
    for (std::string token; in >> token;) {
      items.push_back(std::move(token));
      check_count(label(name), items.size(), max_count);
    }
    return items;
  }
  for (std::size_t start = 0;;) {
    const std::size_t comma = value->find(',', start);
    items.push_back(value->substr(start, comma == std::string::npos ? comma : comma - start));
    if (items.back().empty())
      throw ParameterError(label(name) + ": expected a comma-separated list or @FILE, got '" +
                           *value + "'");
    check_count(label(name), items.size(), max_count);
    if (comma == std::string::npos) return items;
    start = comma + 1;
  }
}

std::optional<std::vector<int>> OptionFields::integers(std::string_view name, int max_count) {
  const auto given = items(name, max_count);
  if (!given) return std::nullopt;
  std::vector<int> out;
  for (const std::string& item : *given) out.push_back(parse_int(item, label(name)));
  return out;
}

std::optional<std::vector<double>> OptionFields::numbers(std::string_view name, int max_count) {
  const auto given = items(name, max_count);
  if (!given) return std::nullopt;
  std::vector<double> out;
  for (const std::string& item : *given) out.push_back(parse_double(item, label(name)));
  return out;
}

// One `--handle V:X,Y,Z` per handle; `V:X,Y,Z:R` gives it a region of radius R.
std::optional<std::vector<Handle>> OptionFields::handles(std::string_view, int max_count) {
  const std::string option = prefix_ + "handle";
  const std::vector<std::string> texts = options_.repeated_option(option);
  if (texts.empty()) return std::nullopt;
  check_count(option, texts.size(), max_count);
  std::vector<Handle> out;
  for (const std::string& given : texts) {
    const std::size_t region = given.find(':', given.find(':') + 1);
    const std::string text = given.substr(0, region);
    const std::size_t colon = text.find(':');
    const std::size_t comma1 = text.find(',', colon + 1);
    const std::size_t comma2 = comma1 == std::string::npos ? comma1 : text.find(',', comma1 + 1);
    if (colon == std::string::npos || comma2 == std::string::npos ||
        text.find(',', comma2 + 1) != std::string::npos)
      throw ParameterError(option + ": expected V:X,Y,Z or V:X,Y,Z:R, got '" + given + "'");
    Handle handle;
    handle.vertex = parse_int(text.substr(0, colon), option + " vertex id");
    handle.position = {parse_double(text.substr(colon + 1, comma1 - colon - 1), option + " X"),
                       parse_double(text.substr(comma1 + 1, comma2 - comma1 - 1), option + " Y"),
                       parse_double(text.substr(comma2 + 1), option + " Z")};
    if (region != std::string::npos) {
      handle.region = parse_double(given.substr(region + 1), option + " region radius R");
      if (!(handle.region >= 0))
        throw ParameterError(option + ": the region radius R must be >= 0, got '" +
                             given.substr(region + 1) + "'");
    }
    out.push_back(handle);
  }
  return out;
}

std::unique_ptr<Fields> OptionFields::object(std::string_view name) {
  if (!is_object(name)) return nullptr;
  return std::make_unique<OptionFields>(options_, label(name) + "-");
}

// ---- shared -------------------------------------------------------------------------------------

int choice(Fields& fields, std::string_view name, const std::optional<std::string>& fallback,
           const std::vector<std::string>& names, const std::string& what) {
  std::string list;
  for (const std::string& n : names) list += (list.empty() ? "" : ", ") + n;
  const auto value = fields.text(name);
  if (!value && !fallback)
    throw ParameterError(what + " needs " + fields.label(name) + ": one of " + list);
  const std::string given = value.value_or(*fallback);
  const auto found = std::find(names.begin(), names.end(), given);
  if (found == names.end())
    throw ParameterError(fields.label(name) + " must be one of " + list + "; got " +
                         fields.quote(given));
  return static_cast<int>(found - names.begin());
}

// ---- numbers ------------------------------------------------------------------------------------

int parse_int(std::string_view text, std::string_view what) {
  int value = 0;
  auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), value);
  if (text.empty() || ec != std::errc() || end != text.data() + text.size())
    throw ParameterError(std::string(what) + ": expected an integer, got '" + std::string(text) +
                         "'");
  return value;
}

double parse_double(std::string_view text, std::string_view what) {
  double value = 0;
  auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), value);
  if (text.empty() || ec != std::errc() || end != text.data() + text.size() ||
      !std::isfinite(value))
    throw ParameterError(std::string(what) + ": expected a finite number, got '" +
                         std::string(text) + "'");
  return value;
}

}  // namespace lapmesh::requests
