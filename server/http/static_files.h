#pragma once
// The page, the sample meshes and the page's npm packages, served by httplib's mount points.
#include "server/http/routes.h"
#include "server/net/httplib.h"

namespace lapmesh::server::http {

// Mounts what `options` names (a warning on stderr for a folder that is missing).
void mount_static_files(httplib::Server& http, const HttpOptions& options);

}  // namespace lapmesh::server::http
