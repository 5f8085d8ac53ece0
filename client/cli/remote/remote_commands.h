// Remote subcommands of the `sigparam` CLI (through the client SDK and a sigparam-server):
//   sigparam jobs list|show|watch|cancel|fetch ...   and   sigparam health --server HOST:PORT
// plus the remote branch of `sigparam bake --server HOST:PORT`.
#pragma once

#include <CLI/CLI.hpp>

#include "../bake_args.h"

namespace sigparam::cli {

// Adds `jobs` (list, show, watch, cancel, fetch) and `health`. Every one takes --server HOST:PORT,
// --token (or env SIGPARAM_TOKEN), --tls-ca, --tls-cert, --tls-key. Exit codes: 0 success,
// 1 the server refused (message on stderr), 2 bad usage / cannot connect; `health` exits 0 only
// when the server reports SERVING for --service ("" = readiness, "liveness" = the process);
// `jobs watch` exits 0 only when the job SUCCEEDED. `jobs show` prints the job's owner and attempts.
void addRemoteCommands(CLI::App& app);

// Bakes through the server with Client::bakeToDirectory: uploads args.mesh_path (and
// args.signal_path), submits with args.options, watches (a progress bar on stderr when it is a TTY,
// plain lines otherwise, nothing with --quiet), then streams every artifact the finished job lists
// (result.glb, texture.png, report.json) into args.out_dir. Returns the process exit code:
// 0 SUCCEEDED, 1 the job FAILED / was CANCELLED / the server refused, 2 bad input files.
int runRemoteBake(BakeCliArgs const& args);

}  // namespace sigparam::cli
