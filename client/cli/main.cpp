// The `sigparam` command-line tool.
#include <CLI/CLI.hpp>
#include <iostream>

int main(int argc, char** argv) {
  CLI::App app{"sigparam: signal-specialized texture atlases"};
  app.require_subcommand(1);
  CLI11_PARSE(app, argc, argv);
  return 0;
}
