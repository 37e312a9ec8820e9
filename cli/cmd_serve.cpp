// lapmesh serve: the HTTP service's options, then server::run (server/serve.h).
//
// Configuration: every option can also come from the environment, --cache-mb from
// LAPMESH_CACHE_MB and so on (LAPMESH_ + the option's name in capitals, '-' as '_'), which is how
// a container is configured; an option on the command line wins over its variable. Read every
// option through setting() so that stays true.

#include <cctype>
#include <cstdlib>
#include <optional>
#include <string>

#include "cli/commands.h"
#include "lapmesh/error.h"
#include "lapmesh/io/read_mesh.h"
#include "server/serve.h"

namespace lapmesh::commands {
namespace {

// The environment variable that mirrors an option: --max-upload-mb -> LAPMESH_MAX_UPLOAD_MB.
std::string environment_name(std::string_view option) {
  std::string name = "LAPMESH_";
  for (char c : option.substr(2))
    name += c == '-' ? '_' : static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  return name;
}

struct Setting {
  std::string value;
  std::string source;  // "--port" or "LAPMESH_PORT", for messages
};

// The option's value from the command line, else from its environment variable.
std::optional<Setting> setting(cli::Args& args, std::string_view option) {
  if (auto value = args.option(option)) return Setting{*value, std::string(option)};
  const std::string variable = environment_name(option);
  if (const char* value = std::getenv(variable.c_str())) return Setting{value, variable};
  return std::nullopt;
}

std::string string_setting(cli::Args& args, std::string_view option, std::string fallback) {
  auto value = setting(args, option);
  return value ? value->value : fallback;
}

// A folder of the checkout (web/, data/, node_modules/) unless the option or its variable names
// one: the checkout is the one around the binary (cli::checkout_root), found when first needed.
std::string checkout_setting(cli::Args& args, std::string_view option, const char* folder) {
  if (auto value = setting(args, option)) return value->value;
  static const std::optional<std::filesystem::path> root = cli::checkout_root("web/index.html");
  if (!root)
    throw ParameterError(std::string(option) + " (or " + environment_name(option) +
                         ") is needed: the binary is not in a lapmesh checkout's build directory "
                         "(no directory above " +
                         cli::binary_dir().string() + " holds web/index.html) to take " + folder +
                         "/ from");
  return (*root / folder).string();
}

int int_setting(cli::Args& args, std::string_view option, int fallback, int low) {
  const auto value = setting(args, option);
  if (!value) return fallback;
  const int parsed = cli::parse_int(value->value, value->source);
  if (parsed < low)
    throw ParameterError(value->source + " must be at least " + std::to_string(low));
  return parsed;
}

std::size_t megabytes(cli::Args& args, std::string_view option, std::size_t fallback) {
  const auto value = setting(args, option);
  if (!value) return fallback;
  const int parsed = cli::parse_int(value->value, value->source);
  if (parsed < 1) throw ParameterError(value->source + " must be at least 1");
  return static_cast<std::size_t>(parsed) << 20;
}

// --token or --token-file (a mounted secret: the token then appears neither in /proc/PID/cmdline
// nor in the environment), either from the command line or else from the environment. An empty
// token is refused rather than taken as "no auth": that is what an unset variable in a compose
// file or an empty secret would otherwise silently do.
std::string token_setting(cli::Args& args) {
  auto token = args.option("--token");
  auto file = args.option("--token-file");
  std::string source = token ? "--token" : "--token-file";
  if (!token && !file) {
    const char* from_env = std::getenv("LAPMESH_TOKEN");
    const char* file_from_env = std::getenv("LAPMESH_TOKEN_FILE");
    if (from_env && file_from_env)
      throw ParameterError("set LAPMESH_TOKEN or LAPMESH_TOKEN_FILE, not both");
    if (from_env) token = from_env, source = "LAPMESH_TOKEN";
    if (file_from_env) file = file_from_env, source = "LAPMESH_TOKEN_FILE";
  }
  if (token && file) throw ParameterError("give --token or --token-file, not both");
  if (!token && !file) return "";
  if (file) {
    try {
      token = read_file_bytes(*file);
    } catch (const InputError& e) {
      throw ParameterError(source + ": " + e.what());
    }
    // `echo T > file` ends the token with a newline that is not part of it.
    while (!token->empty() && std::isspace(static_cast<unsigned char>(token->back())))
      token->pop_back();
  }
  if (token->empty())
    throw ParameterError(source + " is empty (without a token the server serves without auth)");
  // A header value loses surrounding blanks and cannot hold control bytes: such a token could
  // never be sent back.
  for (char c : *token)
    if (c <= ' ' || c == 0x7f)
      throw ParameterError(source + ": the token must be printable ASCII without blanks");
  return *token;
}

}  // namespace

int serve(cli::Args& args) {
  server::install_stop_signals();  // first: a signal at any moment of startup is obeyed
  server::ServeOptions serve;
  server::ServiceOptions& options = serve.service;
  serve.host = string_setting(args, "--host", serve.host);
  serve.port = int_setting(args, "--port", serve.port, 0);
  if (serve.port > 65535) throw ParameterError("the port must be in [0, 65535]");
  options.data_dir = string_setting(args, "--data-dir", "var");
  options.cache_bytes = megabytes(args, "--cache-mb", options.cache_bytes);
  options.workers = int_setting(args, "--workers", options.workers, 1);
  options.max_upload_bytes = megabytes(args, "--max-upload-mb", options.max_upload_bytes);
  options.max_vertices = int_setting(args, "--max-vertices", options.max_vertices, 1);
  options.max_k = int_setting(args, "--max-k", options.max_k, 1);
  options.job_memory_bytes = megabytes(args, "--job-memory-mb", options.job_memory_bytes);
  options.max_index_bytes = megabytes(args, "--max-index-mb", options.max_index_bytes);
  options.max_queued_jobs =
      int_setting(args, "--max-queued-jobs", static_cast<int>(options.max_queued_jobs), 1);
  options.max_request_seconds = int_setting(args, "--max-request-seconds", 30, 1);
  serve.shutdown_seconds = int_setting(args, "--shutdown-seconds", serve.shutdown_seconds, 1);
  serve.token = token_setting(args);
  serve.web_dir = checkout_setting(args, "--web-dir", "web");
  serve.samples_dir = checkout_setting(args, "--samples-dir", "data");
  serve.vendor_dir = checkout_setting(args, "--vendor-dir", "node_modules");
  if (const auto preload = setting(args, "--preload")) serve.preload = preload->value;
  args.positionals({});
  return server::run(serve);
}

}  // namespace lapmesh::commands
