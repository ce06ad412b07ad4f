// The `vilrt` subcommands. Each lives in its own file and registers itself in the explicit table
// in main.cpp: add_<name>(CLI::App&) declares options and the callback.
#pragma once

#include <CLI/CLI.hpp>

namespace vilrt::cli {

void add_inspect(CLI::App& app);
void add_run(CLI::App& app);
void add_export_litevilnet(CLI::App& app);
void add_import(CLI::App& app);
void add_compile(CLI::App& app);
void add_bench(CLI::App& app);
void add_segment(CLI::App& app);  // needs VILRT_HAVE_API (api/)
void add_eval(CLI::App& app);     // needs VILRT_HAVE_API

}  // namespace vilrt::cli
