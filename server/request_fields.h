#pragma once
// What the routes read besides a request's fields (those are requests/fields.h): the JSON body as
// an object (400 otherwise) and the enumerations named in paths and queries (422).
#include <string>

#include <nlohmann/json.hpp>

#include "lapmesh/laplacian.h"
#include "lapmesh/mass.h"

namespace lapmesh::server {

nlohmann::json parse_body_object(const std::string& body);

// Enumerations by name (422 for an unknown one).
LaplacianKind laplacian_kind(const std::string& name);
MassKind mass_kind(const std::string& name);

}  // namespace lapmesh::server
