// vilrt — the command line: compile, inspect, run, bench and segment LiteViLNet models.
#include <fmt/core.h>

#include <CLI/CLI.hpp>

#include "commands.h"
#include "vilrt/error.h"

int main(int argc, char** argv) {
  CLI::App app{"vilrt: graph compiler and runtime for LiteViLNet road segmentation"};
  app.require_subcommand(1);
  app.set_version_flag("--version", "vilrt " VILRT_VERSION);
  // The explicit subcommand table.
#ifdef VILRT_HAVE_COMPILER
  vilrt::cli::add_export_litevilnet(app);
  vilrt::cli::add_import(app);
  vilrt::cli::add_compile(app);
#endif
  vilrt::cli::add_inspect(app);
  vilrt::cli::add_run(app);
  vilrt::cli::add_bench(app);
#ifdef VILRT_HAVE_API
  vilrt::cli::add_segment(app);
  vilrt::cli::add_eval(app);
#endif
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  } catch (const vilrt::Error& e) {
    fmt::print(stderr, "vilrt: error: {}\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    fmt::print(stderr, "vilrt: error: {}\n", e.what());
    return 3;
  }
  return 0;
}
