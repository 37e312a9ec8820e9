// The API's error codes are one table (server/api_error.h): proto/openapi.yaml's list
// (components.x-error-codes, as compiled into the server) names the same codes with the same
// statuses and meanings, neither holding one the other lacks.
#include <map>
#include <regex>
#include <set>
#include <sstream>
#include <string>
#include <utility>

#include <gtest/gtest.h>

#include "server/api_error.h"
#include "server/http/routes.h"

namespace lapmesh::server {
namespace {

// code -> (status, meaning), from the spec's list.
std::map<std::string, std::pair<int, std::string>> spec_error_codes() {
  std::map<std::string, std::pair<int, std::string>> codes;
  std::istringstream spec(http::openapi_yaml());
  const std::regex entry(R"re(^    - \{code: (\w+), status: (\d+), meaning: "([^"]*)"\}$)re");
  bool in_list = false;
  for (std::string line; std::getline(spec, line);) {
    if (line == "  x-error-codes:") {
      in_list = true;
      continue;
    }
    if (!in_list) continue;
    std::smatch match;
    if (!std::regex_match(line, match, entry)) break;  // the list ends
    EXPECT_TRUE(codes.emplace(match[1], std::pair(std::stoi(match[2]), match[3])).second)
        << "listed twice: " << match[1];
  }
  return codes;
}

TEST(ApiErrors, OpenApiListsExactlyTheTable) {
  const auto spec = spec_error_codes();
  ASSERT_FALSE(spec.empty()) << "proto/openapi.yaml has no components.x-error-codes list";
  std::set<std::string> table;
  for (const ErrorCode* error : kApiErrors) {
    const std::string code(error->code);
    EXPECT_TRUE(table.insert(code).second) << "in the table twice: " << code;
    const auto listed = spec.find(code);
    if (listed == spec.end()) {
      ADD_FAILURE() << "proto/openapi.yaml does not list " << code;
      continue;
    }
    EXPECT_EQ(listed->second.first, error->status) << code;
    EXPECT_EQ(listed->second.second, error->meaning) << code;
  }
  for (const auto& [code, listed] : spec)
    EXPECT_TRUE(table.count(code))
        << "proto/openapi.yaml lists " << code << ", which server/api_error.h does not define";
}

TEST(ApiErrors, ErrorCarriesItsTableEntry) {
  const ApiError error(api_errors::spectrum_required, "compute one first");
  EXPECT_EQ(error.status(), 409);
  EXPECT_EQ(error.code(), "spectrum_required");
  EXPECT_EQ(&error.error(), &api_errors::spectrum_required);
}

}  // namespace
}  // namespace lapmesh::server
