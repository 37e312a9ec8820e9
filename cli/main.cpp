// lapmesh: one executable for the service and for offline, scriptable work.
#include <algorithm>
#include <cstdio>
#include <exception>
#include <string>
#include <vector>

#include "cli/commands.h"
#include "lapmesh/error.h"
#include "lapmesh/tuning.h"
#include "requests/json_encode.h"
#include "requests/version.h"

namespace {

struct Command {
  const char* name;
  const char* usage;
  int (*run)(lapmesh::cli::Args&);
};

constexpr Command kCommands[] = {
    {"info", "info MESH [--json]", lapmesh::commands::info},
    {"operators",
     "operators MESH [--laplacian cotan|graph|robust] [--mass voronoi|barycentric] --out DIR",
     lapmesh::commands::operators},
    {"convert", "convert IN OUT [--draco]", lapmesh::commands::convert},
    {"filter",
     "filter MESH --type "
     "lowpass|bandreject|transfer|heat|laplacian_explicit|laplacian_implicit|taubin "
     "[the type's options] --out OUT\n"
     "       lowpass --k K | bandreject --frequencies I,J,... | transfer --gains G0,G1,... | heat "
     "--t T,\n"
     "         each [--laplacian cotan|graph|robust] [--mass voronoi|barycentric] [--basis IN.bin] "
     "[--basis-k K] [--basis-precision float64|float32]\n"
     "       laplacian_explicit [--lambda 0.5] | laplacian_implicit [--t T] [--mass "
     "voronoi|barycentric] |\n"
     "         taubin [--lambda 0.5] [--mu -0.53], each [--weights uniform|cotan|robust] "
     "[--iterations "
     "10]\n"
     "       lists are comma-separated or @FILE (whitespace-separated values)",
     lapmesh::commands::filter},
    {"serve",
     "serve [--host 127.0.0.1] [--port 8080 (0: any)] [--data-dir ./var] [--cache-mb 1024] "
     "[--workers 1] [--token T | --token-file FILE] [--max-upload-mb 256] [--max-vertices 2000000] "
     "[--max-k 500] [--job-memory-mb 8192] [--max-index-mb 128] [--max-queued-jobs 16] [--web-dir "
     "DIR] [--samples-dir "
     "DIR] [--vendor-dir DIR] "
     "[--preload MESH] [--max-request-seconds 30] [--shutdown-seconds 8]\n"
     "     every option also from the environment: --cache-mb from LAPMESH_CACHE_MB, ...",
     lapmesh::commands::serve},
    {"edit",
     "edit MESH [--method laplacian|arap] [--laplacian cotan|graph|robust] (--roi I,J,...|@IDS.txt "
     "| "
     "--roi-center V --roi-radius R) [--anchors I,J,...|@IDS.txt] --handle V:X,Y,Z[:R] [--handle "
     "...] "
     "[--iterations 100 (arap)] --out OUT\n"
     "     or: lapmesh edit MESH --method stretch [--axis x|y|z (y)] [--rate 0.3] "
     "[--laplacian cotan|graph|robust] --out OUT",
     lapmesh::commands::edit},
    {"spectrum",
     "spectrum MESH [--laplacian cotan|graph|robust] [--mass voronoi|barycentric] [--k 100] "
     "[--json "
     "OUT.json] "
     "[--basis OUT.bin [--basis-precision float64|float32]] [--method auto|block|lanczos|dense]",
     lapmesh::commands::spectrum},
};

// Messages quote arguments and file contents: escaped, they cannot drive the terminal.
std::string printable(const std::exception& e) { return lapmesh::printable_utf8(e.what()); }

void print_usage(std::FILE* to) {
  std::fprintf(to, "usage: lapmesh COMMAND ...\n\ncommands:\n");
  for (const Command& command : kCommands) std::fprintf(to, "  lapmesh %s\n", command.usage);
  std::fprintf(to,
               "\nevery command that reads a mesh also takes --weld exact|off|TOLERANCE (default "
               "exact: vertices at identical positions are one; TOLERANCE relative to the "
               "bounding-box diagonal)\n");
}

}  // namespace

int main(int argc, char** argv) {
  lapmesh::tune_process();  // before any thread exists: see lapmesh/tuning.h
  if (argc < 2) {
    print_usage(stderr);
    return 2;
  }
  const std::string name = argv[1];
  if (name == "--help" || name == "-h" || name == "help") {
    print_usage(stdout);
    return 0;
  }
  if (name == "--version") {
    std::printf("lapmesh %s\n", lapmesh::kVersion);
    return 0;
  }
  for (const Command& command : kCommands) {
    if (name != command.name) continue;
    const std::vector<std::string> arguments(argv + 2, argv + argc);
    if (std::find_if(arguments.begin(), arguments.end(), [](const std::string& a) {
          return a == "--help" || a == "-h";
        }) != arguments.end()) {
      std::printf("usage: lapmesh %s\n", command.usage);
      return 0;
    }
    try {
      lapmesh::cli::Args args(arguments);
      return command.run(args);
    } catch (const lapmesh::InputError& e) {
      std::fprintf(stderr, "lapmesh %s: error: %s\n", command.name, printable(e).c_str());
    } catch (const lapmesh::ParameterError& e) {
      std::fprintf(stderr, "lapmesh %s: error: %s\nusage: lapmesh %s\n", command.name,
                   printable(e).c_str(), command.usage);
    } catch (const lapmesh::Cancelled& e) {
      std::fprintf(stderr, "lapmesh %s: cancelled\n", command.name);
      return 1;
    } catch (const lapmesh::SolverError& e) {
      std::fprintf(stderr, "lapmesh %s: error: %s\n", command.name, printable(e).c_str());
      return 1;
    } catch (const lapmesh::IoError& e) {
      std::fprintf(stderr, "lapmesh %s: error: %s\n", command.name, printable(e).c_str());
      return 1;
    } catch (const std::bad_alloc&) {
      std::fprintf(stderr, "lapmesh %s: error: out of memory\n", command.name);
      return 1;
    } catch (const std::exception& e) {
      std::fprintf(stderr, "lapmesh %s: internal error: %s\n", command.name, printable(e).c_str());
      return 1;
    }
    return 2;
  }
  std::fprintf(stderr, "lapmesh: unknown command '%s'\n", lapmesh::printable_utf8(name).c_str());
  print_usage(stderr);
  return 2;
}
