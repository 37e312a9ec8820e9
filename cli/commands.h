#pragma once
// The lapmesh subcommands; main.cpp maps names to these. Each returns the exit status and throws
// InputError / ParameterError for bad input (exit status 2).
#include "cli/cli.h"

namespace lapmesh::commands {

int info(cli::Args& args);
int operators(cli::Args& args);
int convert(cli::Args& args);
int filter(cli::Args& args);
int serve(cli::Args& args);
int edit(cli::Args& args);
int spectrum(cli::Args& args);

}  // namespace lapmesh::commands
