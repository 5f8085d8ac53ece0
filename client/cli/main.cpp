// The `sigparam` command-line tool: local analyze / bake / eval / pack, and (when built with the client
// SDK) remote bakes and job management through a sigparam server.
#include <CLI/CLI.hpp>
#include <iostream>
#include <string>

#include "bake_args.h"
#include "local_commands.h"
#include "sigparam/util/allocator.h"
#ifdef SIGPARAM_WITH_REMOTE
#include "remote/remote_commands.h"
#endif

namespace {

// The subcommands that bake or measure here (argv[1]: the app's only options before one are --help and
// --version). They get the process's memory settings, which may execute the program again
// (util/allocator.h); health, jobs, pack and --help do not pay for that.
bool bakesOrMeasures(int argc, char** argv) {
  if (argc < 2) return false;
  std::string const sub = argv[1];
  return sub == "bake" || sub == "eval" || sub == "analyze";
}

}  // namespace

int main(int argc, char** argv) {
  if (bakesOrMeasures(argc, argv)) sigparam::configureProcessMemory(argv);  // first of all
  CLI::App app{"sigparam: signal-specialized texture atlases (piecewise-linear metric, Tewari et al.)"};
  app.require_subcommand(1);
  app.set_version_flag("--version", "sigparam 0.1.0");
  sigparam::cli::BakeCliArgs bake_args;
  CLI::App* bake = sigparam::cli::addBakeCommand(app, bake_args);
  sigparam::cli::addAnalyzeCommand(app);
  sigparam::cli::addEvalCommand(app);
  sigparam::cli::addPackCommand(app);
#ifdef SIGPARAM_WITH_REMOTE
  sigparam::cli::addRemoteCommands(app);
#endif
  int rc = 0;
  bake->callback([&]() {
    if (bake_args.server.empty()) {
      rc = sigparam::cli::runLocalBake(bake_args);
    } else {
#ifdef SIGPARAM_WITH_REMOTE
      rc = sigparam::cli::runRemoteBake(bake_args);
#else
      std::cerr << "sigparam: this build has no client SDK; --server is unavailable\n";
      rc = 2;
#endif
    }
  });
  try {
    app.parse(argc, argv);
  } catch (CLI::ParseError const& e) {
    return app.exit(e);
  } catch (sigparam::cli::ExitCode const& e) {
    return e.code;
  }
  return rc;
}
