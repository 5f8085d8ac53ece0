// Local subcommands of the `sigparam` CLI: analyze, bake (without --server), eval.
#pragma once

#include <CLI/CLI.hpp>

#include "bake_args.h"

namespace sigparam::cli {

// Thrown by a subcommand's callback to end the program with this exit code (after printing).
struct ExitCode {
  int code;
};

// Registers `analyze`, `eval` and `pack`; returns nothing (each subcommand has its own callback).
void addAnalyzeCommand(CLI::App& app);
void addEvalCommand(CLI::App& app);
void addPackCommand(CLI::App& app);
// Registers `bake`; the args struct is filled by CLI11 and run by runBake().
CLI::App* addBakeCommand(CLI::App& app, BakeCliArgs& args);
// Runs a local bake (args.server empty): reads the files, calls sigparam::bake, writes OUTDIR.
int runLocalBake(BakeCliArgs const& args);

// Prints each warning of a bake's report.json to stderr ("sigparam: warning: ..."), local or remote.
void printReportWarnings(std::string const& report_json);

// The folder a mesh file's relative URIs resolve in (BakeInputs::mesh_dir): its parent, "." when
// the path has none.
std::string folderOf(std::string const& path);

// Reads a whole file; throws CLI::Error-free: returns false and sets err on failure.
bool readFile(std::string const& path, std::string& out, std::string& err);
bool writeFile(std::string const& path, std::string const& data, std::string& err);

}  // namespace sigparam::cli
