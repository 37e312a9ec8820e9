#include "server/http/static_files.h"

#include <cstdio>
#include <string>

namespace lapmesh::server::http {

void mount_static_files(httplib::Server& http, const HttpOptions& options) {
  if (!options.web_dir.empty() && !http.set_mount_point("/", options.web_dir.string()))
    std::fprintf(stderr, "lapmesh serve: warning: no static files: '%s' is not a folder\n",
                 options.web_dir.c_str());
  // The page's libraries, from the installed npm packages (no CDN): only these packages, so
  // the rest of node_modules stays private. Module scripts need a JavaScript type and
  // WebAssembly.instantiateStreaming needs application/wasm. httplib gzips text/* and a bare
  // "application/javascript" on every request (no cache): for three.js that costs far more CPU
  // than it saves on loopback or a LAN (docs/web.md has the figure), so the scripts go out as
  // they are.
  http.set_file_extension_and_mimetype_mapping("js", "application/javascript; charset=utf-8");
  http.set_file_extension_and_mimetype_mapping("mjs", "application/javascript; charset=utf-8");
  http.set_file_extension_and_mimetype_mapping("wasm", "application/wasm");
  if (!options.samples_dir.empty()) http.set_mount_point("/samples/", options.samples_dir.string());
  if (!options.vendor_dir.empty())
    for (const char* package : {"three", "three-mesh-bvh"}) {
      const auto dir = options.vendor_dir / package;
      // Versioned package files: a reload need not fetch (and gzip) them again.
      if (!http.set_mount_point(std::string("/vendor/") + package + "/", dir.string(),
                                {{"Cache-Control", "max-age=3600"}}))
        std::fprintf(stderr, "lapmesh serve: warning: '%s' is not a folder (run npm ci)\n",
                     dir.c_str());
    }
}

}  // namespace lapmesh::server::http
