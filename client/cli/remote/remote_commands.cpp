#include "remote_commands.h"

#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <sstream>

#include "../local_commands.h"
#include "../progress_bar.h"
#include "sigparam/client/client.h"

namespace sigparam::cli {
namespace {

namespace sc = sigparam::client;

// Ends the process with this exit code (after printing); used from CLI11 callbacks.
[[noreturn]] void exitWith(int code) {
  std::cout.flush();
  std::cerr.flush();
  std::exit(code);
}

struct ConnArgs {
  std::string server;
  std::string token;
  std::string tls_ca, tls_cert, tls_key;
};

void addConnOptions(CLI::App* cmd, ConnArgs& c) {
  cmd->add_option("--server", c.server, "sigparam-server address HOST:PORT")->required();
  cmd->add_option("--token", c.token, "bearer token (default: env SIGPARAM_TOKEN)");
  cmd->add_option("--tls-ca", c.tls_ca, "PEM CA certificate(s): use TLS");
  cmd->add_option("--tls-cert", c.tls_cert, "PEM client certificate (mTLS)");
  cmd->add_option("--tls-key", c.tls_key, "PEM client key (mTLS)");
}

bool slurp(std::string const& path, std::string& out) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return false;
  std::ostringstream ss;
  ss << in.rdbuf();
  out = ss.str();
  return true;
}

std::unique_ptr<sc::Client> connectOrExit(std::string const& server, std::string token,
                                          std::string const& ca, std::string const& cert,
                                          std::string const& key) {
  sc::ClientOptions o;
  o.server = server;
  if (token.empty())
    if (char const* env = std::getenv("SIGPARAM_TOKEN")) token = env;
  o.token = token;
  for (auto [path, dst] : {std::pair<std::string const*, std::string*>{&ca, &o.tls_ca_pem},
                           {&cert, &o.tls_cert_pem},
                           {&key, &o.tls_key_pem}}) {
    if (!path->empty() && !slurp(*path, *dst)) {
      std::cerr << "sigparam: cannot read " << *path << "\n";
      exitWith(2);
    }
  }
  o.tls = !o.tls_ca_pem.empty() || !o.tls_cert_pem.empty();
  auto c = sc::Client::connect(o);
  if (!c) {
    std::cerr << "sigparam: " << c.status().toString() << "\n";
    exitWith(2);
  }
  return std::move(*c);
}

std::unique_ptr<sc::Client> connectOrExit(ConnArgs const& a) {
  return connectOrExit(a.server, a.token, a.tls_ca, a.tls_cert, a.tls_key);
}

[[noreturn]] void fail(Status const& st) {
  auto e = sc::Client::lastError();
  std::cerr << "sigparam: " << (e.grpc_code.empty() ? std::string(statusCodeName(st.code())) : e.grpc_code)
            << ": " << st.message() << "\n";
  exitWith(1);
}

std::string jsonEscape(std::string const& s) {
  std::string o;
  for (char c : s) {
    switch (c) {
      case '"': o += "\\\""; break;
      case '\\': o += "\\\\"; break;
      case '\n': o += "\\n"; break;
      default:
        if (static_cast<unsigned char>(c) < 0x20) {
          char b[8];
          std::snprintf(b, sizeof b, "\\u%04x", c);
          o += b;
        } else {
          o += c;
        }
    }
  }
  return o;
}

std::string jobJson(sc::JobInfo const& j) {
  std::ostringstream o;
  o.precision(17);
  o << "{\n  \"id\": \"" << j.id << "\",\n  \"state\": \"" << sc::jobStateName(j.state) << "\",\n"
    << "  \"request_id\": \"" << jsonEscape(j.request_id) << "\",\n"
    << "  \"mesh\": {\"blob\": \"" << j.mesh_blob_id << "\", \"name\": \"" << jsonEscape(j.mesh_name) << "\"},\n"
    << "  \"signal\": {\"blob\": \"" << j.signal_blob_id << "\", \"name\": \"" << jsonEscape(j.signal_name) << "\"},\n"
    << "  \"options\": {\"signal_kind\": \"" << jsonEscape(j.options.signal_kind) << "\", \"metric\": \""
    << jsonEscape(j.options.metric) << "\", \"charts\": \"" << jsonEscape(j.options.charts)
    << "\", \"size\": " << j.options.size << ", \"target_sae\": " << j.options.target_sae
    << ", \"bits\": " << j.options.bits << ", \"gutter\": " << j.options.gutter
    << ", \"stretch_fraction\": " << j.options.stretch_fraction << ", \"threads\": " << j.options.threads
    << ", \"seed\": " << j.options.seed << ", \"max_faces\": " << j.options.max_faces
    << ", \"max_size\": " << j.options.max_size
    << ", \"tune_stretch_fraction\": " << (j.options.tune_stretch_fraction ? "true" : "false") << "},\n"
    << "  \"progress\": {\"stage\": \"" << jsonEscape(j.progress.stage) << "\", \"fraction\": " << j.progress.fraction
    << ", \"iteration\": " << j.progress.iteration << ", \"energy\": " << j.progress.energy << "},\n"
    << "  \"attempt\": " << j.attempt << ",\n"
    << "  \"error\": {\"code\": \"" << j.error_code << "\", \"message\": \"" << jsonEscape(j.error_message) << "\"},\n"
    << "  \"create_time_ms\": " << j.create_time_ms << ", \"start_time_ms\": " << j.start_time_ms
    << ", \"finish_time_ms\": " << j.finish_time_ms << ",\n  \"owner\": \"" << jsonEscape(j.owner) << "\",\n"
    << "  \"attempts\": [";
  for (size_t i = 0; i < j.attempts.size(); ++i) {
    auto const& a = j.attempts[i];
    o << (i ? ",\n    " : "\n    ") << "{\"attempt\": " << a.attempt << ", \"replica\": \"" << jsonEscape(a.replica)
      << "\", \"start_time_ms\": " << a.start_time_ms << ", \"end_time_ms\": " << a.end_time_ms
      << ", \"outcome\": \"" << a.outcome << "\", \"error\": {\"code\": \"" << a.error_code
      << "\", \"message\": \"" << jsonEscape(a.error_message) << "\"}}";
  }
  o << (j.attempts.empty() ? "" : "\n  ") << "],\n  \"artifacts\": [";
  for (size_t i = 0; i < j.artifacts.size(); ++i)
    o << (i ? ", " : "") << "{\"name\": \"" << j.artifacts[i].name << "\", \"size\": " << j.artifacts[i].size
      << ", \"sha256\": \"" << j.artifacts[i].sha256 << "\"}";
  o << "]\n}";
  return o.str();
}

// Progress of a watched job on stderr (progress_bar.h): the stage while it runs, the state
// otherwise; a finished job shows 100 %.
void showJob(ProgressBar& bar, sc::JobInfo const& j) {
  Progress p = j.progress;
  std::string label = j.state == sc::JobState::kRunning ? p.stage : sc::jobStateName(j.state);
  if (label.empty()) label = "starting";
  if (j.state == sc::JobState::kSucceeded) {
    p.overall = 1;
    p.fraction = 1;
  }
  bar.update(label, p);
}

}  // namespace

void addRemoteCommands(CLI::App& app) {
  // Option storage lives as long as the App (the CLI's main keeps it until exit).
  struct Args {
    ConnArgs conn;
    int page_size = 20;
    bool all = false;
    std::string page_token;
    std::string job_id;
    std::string out_dir = ".";
    std::vector<std::string> names;
    bool quiet = false;
    std::string service;
  };
  static Args a;  // one remote subcommand runs per process

  CLI::App* jobs = app.add_subcommand("jobs", "list, show, watch, cancel and fetch jobs on a sigparam server");
  jobs->require_subcommand(1);

  CLI::App* list = jobs->add_subcommand("list", "list jobs, newest first");
  addConnOptions(list, a.conn);
  list->add_option("--page-size", a.page_size, "jobs per page")->capture_default_str();
  list->add_flag("--all", a.all, "follow next_page_token to the end");
  list->add_option("--page-token", a.page_token, "start at this page (printed after a page)");
  list->callback([] {
    auto c = connectOrExit(a.conn);
    std::string token = a.page_token;
    do {
      auto page = c->listJobs(a.page_size, token);
      if (!page) fail(page.status());
      for (auto const& j : page->jobs) {
        char line[512];
        std::snprintf(line, sizeof line, "%-24s %-10s %-8s %5.1f%%  attempt %d  %s", j.id.c_str(),
                      sc::jobStateName(j.state), j.progress.stage.c_str(), 100 * j.progress.fraction, j.attempt,
                      j.error_code.empty() ? "" : (j.error_code + ": " + j.error_message).c_str());
        std::cout << line << "\n";
      }
      token = page->next_page_token;
      if (!a.all && !token.empty()) std::cout << "next page: --page-token " << token << " (or --all)\n";
    } while (a.all && !token.empty());
  });

  CLI::App* show = jobs->add_subcommand("show", "print one job as JSON");
  addConnOptions(show, a.conn);
  show->add_option("JOB_ID", a.job_id, "job id")->required();
  show->callback([] {
    auto c = connectOrExit(a.conn);
    auto j = c->getJob(a.job_id);
    if (!j) fail(j.status());
    std::cout << jobJson(*j) << "\n";
  });

  CLI::App* watch = jobs->add_subcommand("watch", "follow a job's progress until it ends (exit 0 = SUCCEEDED)");
  addConnOptions(watch, a.conn);
  watch->add_option("JOB_ID", a.job_id, "job id")->required();
  watch->add_flag("--quiet", a.quiet, "no progress output");
  watch->callback([] {
    auto c = connectOrExit(a.conn);
    ProgressBar bar(a.quiet, "job " + a.job_id + ": ");
    auto j = c->watch(a.job_id, [&](sc::JobInfo const& job, bool) {
      showJob(bar, job);
      return true;
    });
    bar.end();
    if (!j) fail(j.status());
    std::cout << a.job_id << " " << sc::jobStateName(j->state)
              << (j->error_code.empty() ? "" : " " + j->error_code + ": " + j->error_message) << "\n";
    if (j->state != sc::JobState::kSucceeded) exitWith(1);
  });

  CLI::App* cancel = jobs->add_subcommand("cancel", "cancel a queued or running job");
  addConnOptions(cancel, a.conn);
  cancel->add_option("JOB_ID", a.job_id, "job id")->required();
  cancel->callback([] {
    auto c = connectOrExit(a.conn);
    auto j = c->cancel(a.job_id);
    if (!j) fail(j.status());
    std::cout << a.job_id << " " << sc::jobStateName(j->state) << (j->cancel_requested ? " (cancel requested)" : "")
              << "\n";
  });

  CLI::App* fetch = jobs->add_subcommand("fetch", "download a finished job's artifacts");
  addConnOptions(fetch, a.conn);
  fetch->add_option("JOB_ID", a.job_id, "job id")->required();
  fetch->add_option("-o,--out", a.out_dir, "output directory")->capture_default_str();
  fetch->add_option("--name", a.names, "artifact(s) to fetch (default: every artifact the job lists)");
  fetch->callback([] {
    auto c = connectOrExit(a.conn);
    std::vector<std::string> names = a.names;
    if (names.empty()) {
      auto j = c->getJob(a.job_id);
      if (!j) fail(j.status());
      for (auto const& art : j->artifacts) names.push_back(art.name);
      if (names.empty()) fail(Status(StatusCode::kFailedPrecondition, "job " + a.job_id + " is " +
                                     std::string(sc::jobStateName(j->state)) + ": it has no artifacts yet"));
    }
    std::error_code ec;
    std::filesystem::create_directories(a.out_dir, ec);
    for (auto const& n : names) {
      std::string path = (std::filesystem::path(a.out_dir) / n).string();
      if (Status st = c->fetchToFile(a.job_id, n, path); !st) fail(st);
      std::cout << path << "\n";
    }
  });

  CLI::App* health = app.add_subcommand("health", "grpc.health.v1 check of a server: exit 0 when SERVING");
  addConnOptions(health, a.conn);
  health->add_option("--service", a.service,
                     "health service: \"\" = readiness (the store answers, no drain), \"liveness\" = the process")
      ->capture_default_str();
  health->callback([] {
    auto c = connectOrExit(a.conn);
    auto s = c->healthServing(a.service);
    if (!s) {
      std::cerr << "sigparam: health: " << s.status().toString() << "\n";
      exitWith(1);
    }
    std::cout << (*s ? "SERVING" : "NOT_SERVING") << "\n";
    if (!*s) exitWith(1);
  });
}

int runRemoteBake(BakeCliArgs const& args) {
  BakeInputs in;
  if (!slurp(args.mesh_path, in.mesh_bytes)) {
    std::cerr << "sigparam: cannot read " << args.mesh_path << "\n";
    return 2;
  }
  in.mesh_name = std::filesystem::path(args.mesh_path).filename().string();
  in.mesh_dir = folderOf(args.mesh_path);  // the SDK packs a .gltf with its files before the upload
  if (!args.signal_path.empty()) {
    if (!slurp(args.signal_path, in.signal_bytes)) {
      std::cerr << "sigparam: cannot read " << args.signal_path << "\n";
      return 2;
    }
    in.signal_name = std::filesystem::path(args.signal_path).filename().string();
    in.signal_dir = folderOf(args.signal_path);
  }
  std::unique_ptr<sc::Client> c = connectOrExit(args.server, args.token, args.tls_ca, args.tls_cert, args.tls_key);
  ProgressBar bar(args.quiet);
  sc::BakeEvents events;
  events.submitted = [&](std::string const& id) {
    if (!args.quiet) std::cerr << "job " << id << " submitted to " << args.server << "\n";
  };
  events.job = [&](sc::JobInfo const& j, bool) {
    showJob(bar, j);
    return true;
  };
  sc::BakeFailure failure;
  auto fin = c->bakeToDirectory(in, args.options, args.out_dir, events, &failure);
  bar.end();
  if (!fin) {
    Status const& st = fin.status();
    std::string const& id = failure.job.id;
    std::cerr << "sigparam: ";
    switch (failure.step) {
      case sc::BakeStep::kUploadMesh:
        std::cerr << "upload " << args.mesh_path << ": " << st.toString();
        break;
      case sc::BakeStep::kUploadSignal:
        std::cerr << "upload " << args.signal_path << ": " << st.toString();
        break;
      case sc::BakeStep::kSubmit:
        std::cerr << "submit: " << sc::Client::lastError().grpc_code << ": " << st.message();
        break;
      case sc::BakeStep::kWatch:
        std::cerr << "watch " << id << ": " << st.toString();
        break;
      case sc::BakeStep::kJob:
        std::cerr << "job " << id << " " << sc::jobStateName(failure.job.state) << ": "
                  << failure.job.error_code << ": " << failure.job.error_message;
        break;
      case sc::BakeStep::kFetch:
        std::cerr << "fetch " << failure.artifact << ": " << st.toString();
        break;
    }
    std::cerr << "\n";
    return 1;
  }
  {
    std::string report, err;
    if (readFile((std::filesystem::path(args.out_dir) / "report.json").string(), report, err)) printReportWarnings(report);
  }
  if (!args.quiet) std::cerr << "job " << fin->id << " SUCCEEDED: " << args.out_dir << "\n";
  return 0;
}

}  // namespace sigparam::cli
