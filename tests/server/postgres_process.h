// Test helper: a real PostgreSQL 15 server of the test's own, in a temporary directory on a free
// loopback port (and a Unix socket in that directory), started with Debian's binaries in
// /usr/lib/postgresql/15/bin (package postgresql, scripts/install-deps.sh). PostgreSQL refuses to
// run as root, so when the tests run as root (CI does) every PostgreSQL command runs as the
// unprivileged `postgres` user of that package (runuser -u postgres --). The cluster is copied from
// a template that the first test initdb's (under a file lock, cached in the temp dir), which makes a
// fresh database about a second. Anything that does not work throws: a test that needs PostgreSQL
// fails without it, it never skips. Header-only; no gRPC or database client types.
#pragma once

#include <fcntl.h>
#include <pwd.h>
#include <sys/file.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <stdexcept>
#include <string>

#include "server/server_process.h"

namespace sigparam::test {

class PostgresProcess {
 public:
  static constexpr char const* kBin = "/usr/lib/postgresql/15/bin";

  // extra: more "-c name=value" settings for the server.
  explicit PostgresProcess(std::string extra = "") : extra_(std::move(extra)) {
    if (!std::filesystem::exists(std::string(kBin) + "/postgres"))
      throw std::runtime_error(std::string("PostgreSQL 15 is not installed (no ") + kBin +
                               "/postgres): run scripts/install-deps.sh");
    std::string tmpl = (std::filesystem::temp_directory_path() / "sigparam-pg-XXXXXX").string();
    std::vector<char> buf(tmpl.begin(), tmpl.end());
    buf.push_back('\0');
    if (!mkdtemp(buf.data())) throw std::runtime_error("mkdtemp failed");
    dir_ = buf.data();
    handOver(dir_);
    run("cp -a " + templateDir() + " " + dir_ + "/db", "copy the template cluster");
    port_ = freeLoopbackPort();
    start();
  }
  ~PostgresProcess() {
    (void)std::system((asPostgres() + kBin + "/pg_ctl -D " + dir_ + "/db -m immediate -w stop > /dev/null 2>&1").c_str());
    std::error_code ec;
    std::filesystem::remove_all(dir_, ec);
  }
  PostgresProcess(PostgresProcess const&) = delete;
  PostgresProcess& operator=(PostgresProcess const&) = delete;

  // postgres://sigparam@127.0.0.1:PORT/DB (trust authentication on loopback).
  std::string url(std::string const& db = "postgres") const {
    return "postgres://sigparam@127.0.0.1:" + std::to_string(port_) + "/" + db;
  }
  int port() const { return port_; }
  std::string log() const { return readAll(dir_ + "/server.log"); }

  // Starts the server (again) on the same port and data; returns when it accepts connections.
  void start() {
    run(kBin + std::string("/pg_ctl -D ") + dir_ + "/db -l " + dir_ + "/server.log -w -t 60 -o \"-p " +
            std::to_string(port_) + " -k " + dir_ + " -c listen_addresses=127.0.0.1 -c fsync=off " + extra_ +
            "\" start",
        "start PostgreSQL");
  }
  // Stops it: mode "fast" (disconnects every client, shuts down cleanly) or "immediate" (like a
  // crash: recovery at the next start).
  void stop(std::string const& mode = "fast") {
    run(kBin + std::string("/pg_ctl -D ") + dir_ + "/db -m " + mode + " -w -t 60 stop", "stop PostgreSQL");
  }

 private:
  static bool root() { return ::geteuid() == 0; }
  static std::string asPostgres() { return root() ? "runuser -u postgres -- " : ""; }

  // Gives a directory to the user PostgreSQL runs as.
  static void handOver(std::string const& path) {
    if (!root()) return;
    passwd* pw = ::getpwnam("postgres");
    if (!pw) throw std::runtime_error("running as root, but there is no 'postgres' user to run PostgreSQL as");
    if (::chown(path.c_str(), pw->pw_uid, pw->pw_gid) != 0)
      throw std::runtime_error("cannot hand " + path + " to the postgres user");
  }

  void run(std::string const& cmd, std::string const& what) const {
    std::string log = dir_ + "/cmd.log";
    if (std::system((asPostgres() + cmd + " > " + log + " 2>&1").c_str()) != 0)
      throw std::runtime_error("cannot " + what + ": " + cmd + "\n" + readAll(log) + "\n" + readAll(dir_ + "/server.log"));
  }

  // An initdb'd cluster (superuser sigparam, trust on loopback), made once per machine and user.
  static std::string templateDir() {
    std::string base = (std::filesystem::temp_directory_path() / ("sigparam-pg15-template-" +
                                                                   std::to_string(::geteuid())))
                           .string();
    std::string ready = base + "/db/PG_VERSION";
    int lock = ::open((base + ".lock").c_str(), O_CREAT | O_RDWR, 0600);
    if (lock < 0 || ::flock(lock, LOCK_EX) != 0) throw std::runtime_error("cannot lock " + base + ".lock");
    if (!std::filesystem::exists(ready)) {
      std::error_code ec;
      std::filesystem::remove_all(base, ec);
      std::filesystem::create_directories(base);
      handOver(base);
      std::string log = base + ".initdb.log";
      std::string cmd = asPostgres() + kBin + "/initdb -D " + base + "/db.tmp -U sigparam -A trust -E UTF8 --locale=C --no-sync > " +
                        log + " 2>&1 && " + asPostgres() + "mv " + base + "/db.tmp " + base + "/db";
      if (std::system(cmd.c_str()) != 0) {
        ::close(lock);
        throw std::runtime_error("initdb failed: " + readAll(log));
      }
    }
    ::close(lock);
    return base + "/db";
  }

  std::string extra_;
  std::string dir_;
  int port_ = 0;
};

}  // namespace sigparam::test
