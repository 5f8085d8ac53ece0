#!/usr/bin/python3
"""Consistency checks of the container and Kubernetes deployment (issues 6 and 16).

Usage: deploy_test.py --root REPO --server PATH/sigparam-server [--cli PATH/sigparam]

Parses docker/Dockerfile, docker/postgres/Dockerfile, docker/compose.yml and every manifest of
deploy/ and checks
  * kustomization.yaml lists exactly the other YAML files of deploy/;
  * the farm: a Deployment of interchangeable replicas (replicas >= 2, no per-pod volume claims)
    whose store URL reaches --store as the environment variable SIGPARAM_STORE (the flag's
    fallback, per `sigparam-server --help`) from a Secret, never as an argument or a ConfigMap
    value; the compose file runs at least three sigparam-server replicas on one postgres
    service (built from Debian's postgresql-15 in docker/postgres) that has a volume and a
    health check they wait for;
  * the probes' health services exist on a running sigparam-server (readiness "" SERVING, startup
    and liveness "liveness" SERVING, and liveness is not the readiness service, so that a
    database outage never restarts pods), and the HPA scales the Deployment on CPU and on
    sigparam_queue_depth as a metric that server exports on /metrics;
  * docker/postgres/entrypoint.sh creates its cluster, user, password and database (run for real
    on a free port, as the postgres user when root);
  * ports agree: the ENTRYPOINT's --listen port = EXPOSE = HEALTHCHECK = compose healthcheck and
    container port = containerPort "grpc" = Service port "grpc" = every probe's grpc.port; the
    metrics port of --metrics-port = EXPOSE = containerPort "metrics" = Service "metrics" =
    prometheus.io/port;
  * every probe is a native gRPC probe (startup, readiness, liveness all present);
  * the user is numeric and non-root everywhere (Dockerfile USER, compose user, pod and container
    securityContext runAsUser/runAsGroup, runAsNonRoot), readOnlyRootFilesystem with the data dir
    on a volume (an emptyDir / tmpfs: nothing is kept there with the PostgreSQL store);
  * ENTRYPOINT and HEALTHCHECK are exec form (JSON arrays);
  * terminationGracePeriodSeconds and compose stop_grace_period exceed --drain-seconds, and the
    liveness probe cannot kill a draining pod (periodSeconds x failureThreshold > drain);
  * the Dockerfile's RUN lines call only scripts/install-deps.sh and scripts/build.sh (builder),
    apt-get (runtime stage) and file moves (mkdir, cp, chown, ldconfig, user creation, rm);
  * every flag passed in deploy/ and docker/ appears in `sigparam-server --help`, and every
    $(VAR) in args is a key of the ConfigMap loaded with envFrom;
  * when --cli is given and the host is Debian bookworm (the image's base), the runtime stage's
    apt-get list covers the Debian packages of every library `ldd` reports for both binaries
    (libc6, libstdc++6, libgcc-s1 come with the base image).
Exit status 0 when all checks pass; every failure is printed.
"""

import argparse
import json
import os
import pwd
import re
import shlex
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time

import yaml

failures = []


def check(cond, msg):
    if not cond:
        failures.append(msg)
    return cond


def load_yaml_docs(path):
    with open(path, encoding="utf-8") as f:
        return [d for d in yaml.safe_load_all(f) if d is not None]


# ------------------------------------------------------------------------------------------ Dockerfile
def parse_dockerfile(path):
    """Returns a list of (stage_index, INSTRUCTION, argument text) with continuations joined."""
    with open(path, encoding="utf-8") as f:
        raw = f.read().splitlines()
    instrs, buf = [], ""
    for line in raw:
        s = line.strip()
        if not buf and (not s or s.startswith("#")):
            continue
        if buf and s.startswith("#"):
            continue  # comment inside a continuation
        if s.endswith("\\"):
            buf += s[:-1] + " "
            continue
        buf += s
        instrs.append(buf)
        buf = ""
    out, stage = [], -1
    for text in instrs:
        m = re.match(r"(\w+)\s*(.*)", text, re.S)
        name, arg = m.group(1).upper(), m.group(2).strip()
        if name == "FROM":
            stage += 1
        out.append((stage, name, arg))
    return out


def exec_form(arg):
    """The JSON array of an exec-form instruction, or None for shell form."""
    try:
        v = json.loads(arg)
    except ValueError:
        return None
    return v if isinstance(v, list) and all(isinstance(x, str) for x in v) else None


ALLOWED_BUILDER = [
    re.compile(r"^scripts/install-deps\.sh$"),
    re.compile(r"^(BUILD_DIR=\S+ )?scripts/build\.sh( -D\w+=\w+)*$"),
]
FILE_MOVES = re.compile(r"^(mkdir|cp|mv|ln|chown|chmod|rm|ldconfig|groupadd|useradd)(\s|$)")
APT = re.compile(r"^apt-get (update|install)(\s|$)")


def split_commands(run_arg):
    return [c.strip() for c in re.split(r"&&|;", run_arg) if c.strip()]


def flag_tokens(argv):
    """Names of the --flags in an argument list (both '--x v' and '--x=v')."""
    return [a.split("=", 1)[0] for a in argv if a.startswith("--")]


def flag_value(argv, name):
    for i, a in enumerate(argv):
        if a == name and i + 1 < len(argv):
            return argv[i + 1]
        if a.startswith(name + "="):
            return a.split("=", 1)[1]
    return None


def port_of(addr):
    return int(addr.rsplit(":", 1)[1])


def numeric_user(spec):
    """'10001:10001' -> (10001, 10001); names or root -> None."""
    m = re.fullmatch(r"(\d+)(?::(\d+))?", str(spec))
    if not m:
        return None
    return int(m.group(1)), int(m.group(2)) if m.group(2) else None


def free_port():
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def live_checks(server, cli, probe_services, metric_names):
    tmp = tempfile.mkdtemp(prefix="deploy-test-")
    mport = free_port()
    log = open(os.path.join(tmp, "server.log"), "w")
    proc = subprocess.Popen([server, "--listen", "127.0.0.1:0", "--port-file", os.path.join(tmp, "port"),
                             "--data-dir", os.path.join(tmp, "data"), "--metrics-port", str(mport)],
                            stdout=log, stderr=log)
    try:
        deadline = time.time() + 30
        while not os.path.exists(os.path.join(tmp, "port")) and time.time() < deadline and proc.poll() is None:
            time.sleep(0.05)
        if not check(os.path.exists(os.path.join(tmp, "port")), "sigparam-server did not start"):
            return
        addr = "127.0.0.1:" + open(os.path.join(tmp, "port")).read().strip()
        for probe, service in probe_services.items():
            r = subprocess.run([cli, "health", "--service", service, "--server", addr], capture_output=True, text=True)
            check(r.returncode == 0 and r.stdout.strip() == "SERVING",
                  f"{probe}: health service {service!r} on a running server: {r.stdout.strip()} {r.stderr.strip()}")
        body = ""
        for _ in range(50):
            try:
                with socket.create_connection(("127.0.0.1", mport), timeout=2) as sock:
                    sock.sendall(b"GET /metrics HTTP/1.0\r\n\r\n")
                    body = b"".join(iter(lambda: sock.recv(65536), b"")).decode()
                break
            except OSError:
                time.sleep(0.1)
        for name in metric_names:
            check(re.search(rf"^{re.escape(name)}[ {{]", body, re.M) is not None,
                  f"HPA metric {name} is not on the server's /metrics")
    finally:
        proc.terminate()
        proc.wait(timeout=30)
        shutil.rmtree(tmp, ignore_errors=True)


def postgres_entrypoint_check(script):
    """Runs the database image's entrypoint on a free port and logs in with its password."""
    tmp = tempfile.mkdtemp(prefix="deploy-test-pg-")
    as_postgres = []
    if os.geteuid() == 0:
        pw = pwd.getpwnam("postgres")
        os.chown(tmp, pw.pw_uid, pw.pw_gid)
        as_postgres = ["runuser", "-u", "postgres", "--"]
    # A copy the postgres user can read wherever the checkout is.
    shutil.copy(script, os.path.join(tmp, "entrypoint.sh"))
    script = os.path.join(tmp, "entrypoint.sh")
    port = free_port()
    env = ["env", f"PGDATA={tmp}/data", f"PGPORT={port}", "POSTGRES_USER=farm", "POSTGRES_PASSWORD=s3cret",
           "POSTGRES_DB=jobs"]
    log = open(os.path.join(tmp, "log"), "w")
    # (the unix socket in tmp: the server is not the machine's own)
    proc = subprocess.Popen(as_postgres + env + ["sh", script, "-k", tmp], stdout=log, stderr=log)
    try:
        url = f"postgres://farm@127.0.0.1:{port}/jobs"
        ok = False
        for _ in range(150):
            r = subprocess.run(["psql", url, "-tAc", "SELECT current_database()"], capture_output=True, text=True,
                               env=dict(os.environ, PGPASSWORD="s3cret", PGCONNECT_TIMEOUT="2"))
            if r.returncode == 0:
                ok = r.stdout.strip() == "jobs"
                break
            time.sleep(0.2)
        check(ok, "docker/postgres/entrypoint.sh: no database 'jobs' for user 'farm' with its password: " +
              open(os.path.join(tmp, "log")).read()[-2000:])
        r = subprocess.run(["psql", url, "-tAc", "SELECT 1"], capture_output=True, text=True,
                           env=dict(os.environ, PGPASSWORD="wrong", PGCONNECT_TIMEOUT="2"))
        check(r.returncode != 0, "docker/postgres/entrypoint.sh: a wrong password is accepted")
    finally:
        proc.send_signal(signal.SIGINT)  # the image's STOPSIGNAL: a fast shutdown
        try:
            proc.wait(timeout=30)
        except subprocess.TimeoutExpired:
            proc.kill()
        shutil.rmtree(tmp, ignore_errors=True)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--root", required=True)
    ap.add_argument("--server", required=True, help="sigparam-server binary (for --help)")
    ap.add_argument("--cli", help="sigparam binary (for the ldd check)")
    args = ap.parse_args()
    root = args.root

    help_text = subprocess.run([args.server, "--help"], capture_output=True, text=True, check=True).stdout
    known_flags = set(re.findall(r"(--[a-z][a-z0-9-]*)", help_text))
    check("--drain-seconds" in known_flags, "sigparam-server --help does not list --drain-seconds")
    drain_default = float(re.search(r"--drain-seconds \S*?=([0-9.]+)", help_text).group(1))

    def check_flags(where, argv):
        for f in flag_tokens(argv):
            check(f in known_flags, f"{where}: flag {f} is not in sigparam-server --help")

    # ---- Dockerfile
    dpath = os.path.join(root, "docker", "Dockerfile")
    instrs = parse_dockerfile(dpath)
    stages = max(s for s, _, _ in instrs) + 1
    check(stages >= 2, "Dockerfile: not multi-stage")
    froms = [a for _, n, a in instrs if n == "FROM"]
    check(froms[0].split()[0] == "debian:bookworm", f"Dockerfile: builder is {froms[0]}, not debian:bookworm")
    check(froms[-1].split()[0] == "debian:bookworm-slim", f"Dockerfile: runtime is {froms[-1]}")
    last = stages - 1
    builder_cmds, runtime_cmds = [], []
    for s, n, a in instrs:
        if n != "RUN":
            continue
        check(exec_form(a) is None, f"Dockerfile: RUN {a}: expected shell form")
        (runtime_cmds if s == last else builder_cmds).extend(split_commands(a))
    saw_install = saw_build = False
    for c in builder_cmds:
        if ALLOWED_BUILDER[0].match(c):
            saw_install = True
        elif ALLOWED_BUILDER[1].match(c):
            saw_build = True
            check("-DSIGPARAM_BUILD_TESTS=OFF" in c and "-DSIGPARAM_BUILD_BENCH=OFF" in c,
                  f"Dockerfile: build without -DSIGPARAM_BUILD_TESTS=OFF -DSIGPARAM_BUILD_BENCH=OFF: {c}")
        else:
            check(FILE_MOVES.match(c), f"Dockerfile builder RUN runs something else: {c!r}")
    check(saw_install, "Dockerfile: builder does not run scripts/install-deps.sh")
    check(saw_build, "Dockerfile: builder does not run scripts/build.sh")
    apt_packages = []
    for c in runtime_cmds:
        if APT.match(c):
            toks = c.split()
            if toks[1] == "install":
                check("--no-install-recommends" in toks, f"Dockerfile runtime: {c!r} without --no-install-recommends")
                apt_packages += [t for t in toks[2:] if not t.startswith("-")]
        else:
            check(FILE_MOVES.match(c), f"Dockerfile runtime RUN runs something else: {c!r}")
    check(apt_packages, "Dockerfile runtime: no apt-get install of runtime libraries")

    def last_instr(name, stage=last):
        v = [a for s, n, a in instrs if n == name and s == stage]
        return v[-1] if v else None

    entry = exec_form(last_instr("ENTRYPOINT") or "")
    check(entry is not None, "Dockerfile: ENTRYPOINT is not exec form")
    entry = entry or []
    check(entry[:1] == ["/usr/local/bin/sigparam-server"], f"Dockerfile: ENTRYPOINT {entry} does not start the server")
    cmd = exec_form(last_instr("CMD") or "[]")
    check(cmd is not None, "Dockerfile: CMD is not exec form")
    cmd = cmd or []
    check_flags("Dockerfile ENTRYPOINT", entry)
    check_flags("Dockerfile CMD", cmd)
    listen = flag_value(entry, "--listen")
    check(listen is not None, "Dockerfile: ENTRYPOINT has no --listen")
    grpc_port = port_of(listen) if listen else 50051
    data_dir = flag_value(entry, "--data-dir")
    check(data_dir is not None, "Dockerfile: ENTRYPOINT has no --data-dir")
    data_dir = data_dir or "/data"  # keep checking the rest
    metrics_port = int(flag_value(cmd, "--metrics-port") or 0)
    check(metrics_port > 0, "Dockerfile: CMD does not enable --metrics-port")
    image_drain = float(flag_value(entry + cmd, "--drain-seconds") or drain_default)

    exposed = set()
    for s, n, a in instrs:
        if n == "EXPOSE" and s == last:
            exposed |= {int(p.split("/")[0]) for p in a.split()}
    check(grpc_port in exposed, f"Dockerfile: gRPC port {grpc_port} not in EXPOSE {sorted(exposed)}")
    check(metrics_port in exposed, f"Dockerfile: metrics port {metrics_port} not in EXPOSE {sorted(exposed)}")

    hc = last_instr("HEALTHCHECK") or ""
    m = re.search(r"CMD\s+(\[.*\])\s*$", hc)
    hc_cmd = exec_form(m.group(1)) if m else None
    check(hc_cmd is not None, "Dockerfile: HEALTHCHECK CMD is not exec form")
    hc_cmd = hc_cmd or []
    check(hc_cmd[:2] == ["/usr/local/bin/sigparam", "health"], f"Dockerfile: HEALTHCHECK {hc_cmd} is not sigparam health")
    hc_server = flag_value(hc_cmd, "--server")
    check(hc_server is not None and port_of(hc_server) == grpc_port,
          f"Dockerfile: HEALTHCHECK --server {hc_server} is not port {grpc_port}")

    user = last_instr("USER")
    uid = numeric_user(user) if user else None
    check(uid is not None, f"Dockerfile: USER {user!r} is not numeric uid:gid")
    check(uid is not None and uid[0] != 0 and uid[1] not in (0, None),
          f"Dockerfile: USER {user!r} is root or has no numeric group")
    uid = uid or (-1, -1)
    workdir = last_instr("WORKDIR")
    volumes = " ".join(a for s, n, a in instrs if n == "VOLUME" and s == last)
    check(workdir == data_dir, f"Dockerfile: WORKDIR {workdir} is not the data dir {data_dir}")
    check(data_dir and data_dir in volumes, f"Dockerfile: data dir {data_dir} is not a VOLUME")
    check(re.search(rf"chown\s+{uid[0]}:{uid[1]}\s+{re.escape(data_dir or '')}\b",
                    " ".join(runtime_cmds)) is not None,
          f"Dockerfile: {data_dir} is not chowned to {uid[0]}:{uid[1]}")

    # ---- Runtime libraries vs ldd (only meaningful on the image's own distribution)
    if args.cli:
        try:
            with open("/etc/os-release", encoding="utf-8") as f:
                bookworm = "VERSION_CODENAME=bookworm" in f.read()
        except OSError:
            bookworm = False
        if bookworm:
            libs = set()
            for binary in (args.server, args.cli):
                out = subprocess.run(["ldd", binary], capture_output=True, text=True, check=True).stdout
                libs |= {lib for lib in re.findall(r"=>\s+(/\S+)", out) if "libsigparam_client" not in lib}
            # One dpkg -S for all of them (the project's own libsigparam_client is copied from the
            # builder); a library is found under its ldd path or its resolved (usrmerge) path.
            queries = sorted(libs | {os.path.realpath(lib) for lib in libs})
            r = subprocess.run(["dpkg", "-S"] + queries, capture_output=True, text=True)
            owner = {}
            for line in r.stdout.splitlines():
                pkgs, path = line.split(": ", 1)
                owner[path.strip()] = pkgs.split(",")[0].split(":")[0].strip()
            needed = set()
            for lib in sorted(libs):
                pkg = owner.get(lib) or owner.get(os.path.realpath(lib))
                if check(pkg is not None, f"ldd: {lib} belongs to no Debian package"):
                    needed.add(pkg)
            missing = needed - set(apt_packages) - {"libc6", "libstdc++6", "libgcc-s1"}
            check(not missing, f"Dockerfile runtime: apt-get install misses {sorted(missing)} (from ldd)")
        else:
            print("deploy_test: host is not Debian bookworm; ldd/package check skipped")

    # ---- .dockerignore excludes build trees
    ign_path = os.path.join(root, ".dockerignore")
    if check(os.path.exists(ign_path), ".dockerignore missing at the repository root (build context)"):
        ign = open(ign_path, encoding="utf-8").read().split()
        check(any(p.startswith("build") for p in ign), ".dockerignore does not exclude build directories")
        check(".git" in ign, ".dockerignore does not exclude .git")

    # ---- compose
    compose = load_yaml_docs(os.path.join(root, "docker", "compose.yml"))[0]
    services = compose.get("services", {})
    servers = {n: v for n, v in services.items() if str(v.get("image", "")).startswith("sigparam-server")}
    check(len(servers) >= 3, f"compose: fewer than three sigparam-server replicas ({sorted(servers)})")
    host_ports = []
    for name, svc in servers.items():
        where = f"compose {name}"
        argv = [str(x) for x in svc.get("command", cmd)]
        check(isinstance(svc.get("command", []), list), f"{where}: command is not a list")
        check_flags(where, argv)
        check(flag_value(argv, "--store") is None, f"{where}: --store in the command (use SIGPARAM_STORE)")
        drain = float(flag_value(argv, "--drain-seconds") or drain_default)
        sgp = str(svc.get("stop_grace_period", "10s"))
        m = re.fullmatch(r"(?:(\d+)m)?(?:(\d+)s)?", sgp)
        grace = (int(m.group(1) or 0) * 60 + int(m.group(2) or 0)) if m else 0
        check(grace > drain, f"{where}: stop_grace_period {sgp} does not exceed --drain-seconds {drain}")
        svc_metrics = int(flag_value(argv, "--metrics-port") or 0)
        check(svc_metrics == metrics_port, f"{where}: --metrics-port {svc_metrics} != image's {metrics_port}")
        hct = svc.get("healthcheck", {}).get("test", [])
        check(hct[:1] == ["CMD"] and hct[1:3] == ["/usr/local/bin/sigparam", "health"],
              f"{where}: healthcheck {hct} is not exec-form sigparam health")
        hs = flag_value(hct, "--server")
        check(hs is not None and port_of(hs) == grpc_port, f"{where}: healthcheck --server {hs} != {grpc_port}")
        u = numeric_user(svc.get("user", ""))
        check(u is not None and u[0] != 0 and u == uid, f"{where}: user {svc.get('user')!r} != image's {uid}")
        check(svc.get("read_only") is True, f"{where}: read_only root filesystem not set")
        check(data_dir in svc.get("tmpfs", []) or any(str(v).endswith(":" + data_dir) for v in svc.get("volumes", [])),
              f"{where}: the data dir {data_dir} is neither a tmpfs nor a volume (read-only root)")
        container_ports = set()
        for p in svc.get("ports", []):
            hp, cp = str(p).rsplit(":", 1)
            container_ports.add(int(cp))
            host_ports.append(hp)
        check(grpc_port in container_ports and metrics_port in container_ports,
              f"{where}: ports {sorted(container_ports)} do not publish {grpc_port} and {metrics_port}")
        store = str(svc.get("environment", {}).get("SIGPARAM_STORE", ""))
        m = re.match(r"postgres(?:ql)?://(?:[^@/]*@)?([^:/]+)", store)
        check(m is not None, f"{where}: SIGPARAM_STORE {store!r} is not a postgres:// URL")
        db = m.group(1) if m else ""
        check(db in services, f"{where}: the store's host {db!r} is not a compose service")
        dep = svc.get("depends_on", {})
        check(isinstance(dep, dict) and dep.get(db, {}).get("condition") == "service_healthy",
              f"{where}: does not wait for {db} to be healthy")
    check(len(set(host_ports)) == len(host_ports), f"compose: host ports collide {host_ports}")
    pg_services = [n for n in services if n not in servers]
    check(len(pg_services) == 1, f"compose: expected one database service besides the servers, got {pg_services}")
    for name in pg_services:
        pg = services[name]
        check(pg.get("build", {}).get("context") == "postgres", f"compose {name}: not built from docker/postgres")
        check("healthcheck" in pg, f"compose {name}: no healthcheck")
        vols = [str(v).split(":")[0] for v in pg.get("volumes", [])]
        check(vols and all(v in (compose.get("volumes") or {}) for v in vols),
              f"compose {name}: its data is not on a declared volume ({vols})")
    pg_instrs = parse_dockerfile(os.path.join(root, "docker", "postgres", "Dockerfile"))
    check([a.split()[0] for _, n, a in pg_instrs if n == "FROM"] == ["debian:bookworm-slim"],
          "docker/postgres/Dockerfile: not FROM debian:bookworm-slim")
    pg_runs = " ".join(a for _, n, a in pg_instrs if n == "RUN")
    check(re.search(r"apt-get install .*\bpostgresql-15\b", pg_runs) is not None,
          "docker/postgres/Dockerfile: does not install Debian's postgresql-15")

    # ---- Kubernetes
    ddir = os.path.join(root, "deploy")
    yaml_files = sorted(f for f in os.listdir(ddir) if f.endswith((".yaml", ".yml")))
    kust = load_yaml_docs(os.path.join(ddir, "kustomization.yaml"))[0]
    check(sorted(kust.get("resources", [])) == sorted(f for f in yaml_files if f != "kustomization.yaml"),
          f"kustomization resources {kust.get('resources')} != files {yaml_files}")
    objs = {}
    for f in yaml_files:
        if f == "kustomization.yaml":
            continue
        for d in load_yaml_docs(os.path.join(ddir, f)):
            check("apiVersion" in d and "kind" in d and "name" in d.get("metadata", {}),
                  f"{f}: object without apiVersion/kind/metadata.name")
            objs.setdefault(d["kind"], []).append(d)
    for kind in ["Namespace", "ConfigMap", "Deployment", "Service", "HorizontalPodAutoscaler",
                 "PodDisruptionBudget"]:
        check(kind in objs, f"deploy/: no {kind}")
    ns = objs.get("Namespace", [{}])[0].get("metadata", {}).get("name")
    for kind, lst in objs.items():
        for o in lst:
            if kind != "Namespace":
                check(o["metadata"].get("namespace") == ns, f"{kind} {o['metadata']['name']}: not in namespace {ns}")

    check("StatefulSet" not in objs, "deploy/: a StatefulSet (replicas of a farm are interchangeable)")
    sts = objs.get("Deployment", [{}])[0]
    spec = sts.get("spec", {})
    pod = spec.get("template", {}).get("spec", {})
    labels = spec.get("template", {}).get("metadata", {}).get("labels", {})
    check(spec.get("replicas", 1) >= 2, "Deployment: replicas < 2")
    check("volumeClaimTemplates" not in spec, "Deployment: per-replica volume claims")
    check(spec.get("selector", {}).get("matchLabels", {}).items() <= labels.items(),
          "Deployment: selector does not match the pod labels")
    svc = objs.get("Service", [{}])[0]
    check(svc.get("spec", {}).get("selector", {}).items() <= labels.items(), "Service: selector misses the pods")
    cms = {c["metadata"]["name"]: c.get("data", {}) for c in objs.get("ConfigMap", [])}

    containers = pod.get("containers", [])
    check(len(containers) == 1, "Deployment: expected one container")
    c = containers[0] if containers else {}
    env_keys = set()
    for ef in c.get("envFrom", []):
        name = ef.get("configMapRef", {}).get("name")
        check(name in cms, f"Deployment: envFrom ConfigMap {name} not in deploy/")
        env_keys |= set(cms.get(name, {}))
    for e in c.get("env", []):
        env_keys.add(e["name"])
    # The store's URL: from a Secret into SIGPARAM_STORE, the --store flag's environment fallback.
    check(re.search(r"--store\b[^\n]*\(Env:SIGPARAM_STORE\)", help_text) is not None,
          "sigparam-server --help: --store does not read the environment variable SIGPARAM_STORE")
    store_env = [e for e in c.get("env", []) if e.get("name") == "SIGPARAM_STORE"]
    check(len(store_env) == 1 and "secretKeyRef" in store_env[0].get("valueFrom", {}),
          "Deployment: SIGPARAM_STORE does not come from a Secret (secretKeyRef)")
    for data in cms.values():
        check("SIGPARAM_STORE" not in data and not any("postgres://" in str(v) for v in data.values()),
              "ConfigMap: holds the store's URL (it belongs in the Secret)")

    def resolve(v):
        def sub(m):
            check(m.group(1) in env_keys, f"Deployment args: $({m.group(1)}) is not a ConfigMap key or env variable")
            for data in cms.values():
                if m.group(1) in data:
                    return str(data[m.group(1)])
            return m.group(0)
        return re.sub(r"\$\((\w+)\)", sub, str(v))

    check("command" not in c, "Deployment: container overrides the image ENTRYPOINT with command:")
    k_args = [resolve(a) for a in c.get("args", [])]
    check_flags("Deployment args", k_args)
    for fixed in ("--listen", "--data-dir", "--store"):
        check(flag_value(k_args, fixed) is None, f"Deployment args carry {fixed}")
    k_drain = float(flag_value(k_args, "--drain-seconds") or drain_default)
    k_metrics = int(flag_value(k_args, "--metrics-port") or 0)
    tgps = pod.get("terminationGracePeriodSeconds", 30)
    check(tgps > k_drain, f"Deployment: terminationGracePeriodSeconds {tgps} <= --drain-seconds {k_drain}")
    check(image_drain < tgps, f"image --drain-seconds {image_drain} >= terminationGracePeriodSeconds {tgps}")

    cports = {p.get("name"): p.get("containerPort") for p in c.get("ports", [])}
    check(cports.get("grpc") == grpc_port, f"containerPort grpc {cports.get('grpc')} != {grpc_port}")
    check(cports.get("metrics") == metrics_port == k_metrics,
          f"metrics: containerPort {cports.get('metrics')}, --metrics-port {k_metrics}, image {metrics_port}")
    sports = {p.get("name"): p for p in svc.get("spec", {}).get("ports", [])}
    for name, want in (("grpc", grpc_port), ("metrics", metrics_port)):
        p = sports.get(name, {})
        check(p.get("port") == want, f"Service port {name} {p.get('port')} != {want}")
        check(p.get("targetPort") in (name, want), f"Service {name} targetPort {p.get('targetPort')}")
    ann = spec.get("template", {}).get("metadata", {}).get("annotations", {})
    check(str(ann.get("prometheus.io/port")) == str(metrics_port), f"prometheus.io/port {ann.get('prometheus.io/port')}")

    for probe in ("startupProbe", "readinessProbe", "livenessProbe"):
        p = c.get(probe)
        if not check(p is not None, f"Deployment: no {probe}"):
            continue
        check(set(p) & {"grpc", "httpGet", "tcpSocket", "exec"} == {"grpc"}, f"{probe}: not a gRPC probe")
        check(p.get("grpc", {}).get("port") == grpc_port, f"{probe}: grpc.port {p.get('grpc', {}).get('port')}")
    probe_services = {probe: (c.get(probe) or {}).get("grpc", {}).get("service", "")
                      for probe in ("startupProbe", "readinessProbe", "livenessProbe")}
    for probe in ("startupProbe", "livenessProbe"):
        check(probe_services[probe] != probe_services["readinessProbe"],
              f"{probe}: asks the readiness service {probe_services['readinessProbe']!r} (a database outage "
              "would restart the pods)")
    lp = c.get("livenessProbe", {})
    check(lp.get("periodSeconds", 10) * lp.get("failureThreshold", 3) > k_drain,
          "livenessProbe: periodSeconds x failureThreshold <= --drain-seconds (kills draining pods)")

    psc, csc = pod.get("securityContext", {}), c.get("securityContext", {})
    for where, sc in (("pod", psc), ("container", csc)):
        check(sc.get("runAsNonRoot") is True, f"{where} securityContext: runAsNonRoot not true")
        check(sc.get("runAsUser") == uid[0], f"{where} securityContext: runAsUser {sc.get('runAsUser')} != {uid[0]}")
        check(sc.get("runAsGroup") == uid[1], f"{where} securityContext: runAsGroup {sc.get('runAsGroup')} != {uid[1]}")
    check(psc.get("fsGroup") == uid[1], f"pod securityContext: fsGroup {psc.get('fsGroup')} != {uid[1]}")
    check(csc.get("readOnlyRootFilesystem") is True, "container: readOnlyRootFilesystem not true")
    check(csc.get("allowPrivilegeEscalation") is False, "container: allowPrivilegeEscalation not false")
    mounts = {m["mountPath"]: m["name"] for m in c.get("volumeMounts", [])}
    volumes = {v["name"]: v for v in pod.get("volumes", [])}
    check(mounts.get(data_dir) in volumes, f"data dir {data_dir} is not on a volume ({mounts}, {sorted(volumes)})")

    res = c.get("resources", {})
    for kind in ("requests", "limits"):
        check({"cpu", "memory"} <= set(res.get(kind, {})), f"container resources.{kind} lacks cpu or memory")

    hpa = objs.get("HorizontalPodAutoscaler", [{}])[0]
    check(hpa.get("apiVersion") == "autoscaling/v2", "HPA: not autoscaling/v2")
    ref = hpa.get("spec", {}).get("scaleTargetRef", {})
    check(ref.get("kind") == "Deployment" and ref.get("name") == sts.get("metadata", {}).get("name"),
          f"HPA: scaleTargetRef {ref} is not the Deployment")
    hpa_metrics = hpa.get("spec", {}).get("metrics", [])
    check(any(m.get("resource", {}).get("name") == "cpu" for m in hpa_metrics), "HPA: no CPU metric")
    queue_metrics = [m.get("external", {}).get("metric", {}).get("name") for m in hpa_metrics if m.get("type") == "External"]
    check("sigparam_queue_depth" in queue_metrics, f"HPA: no External metric sigparam_queue_depth ({queue_metrics})")

    # ---- a running server answers the probes' health services and exports the HPA's metrics
    if args.cli:
        live_checks(args.server, args.cli, probe_services, [m for m in queue_metrics if m])
    # ---- the local farm's database image script, for real
    postgres_entrypoint_check(os.path.join(root, "docker", "postgres", "entrypoint.sh"))
    pdb = objs.get("PodDisruptionBudget", [{}])[0]
    check(pdb.get("spec", {}).get("selector", {}).get("matchLabels", {}).items() <= labels.items(),
          "PDB: selector misses the pods")

    # ---- any other flag-looking token in deploy/ and docker/ (comments excluded by YAML parsing)
    def walk(v):
        if isinstance(v, dict):
            for x in v.values():
                yield from walk(x)
        elif isinstance(v, list):
            for x in v:
                yield from walk(x)
        elif isinstance(v, str):
            yield v
    for f in yaml_files:
        for d in load_yaml_docs(os.path.join(ddir, f)):
            for s in walk(d):
                for tok in shlex.split(s) if s.startswith("--") else []:
                    if tok.startswith("--"):
                        check(tok.split("=")[0] in known_flags or tok.split("=")[0] == "--server",
                              f"deploy/{f}: flag {tok} not in sigparam-server --help")

    if failures:
        for m in failures:
            print("FAIL:", m)
        print(f"deploy_test: {len(failures)} failure(s)")
        return 1
    print(f"deploy_test: all checks passed (gRPC port {grpc_port}, metrics {metrics_port}, uid {uid[0]}:{uid[1]}, "
          f"drain {k_drain}s < grace {tgps}s, {len(apt_packages)} runtime packages, "
          f"{len(known_flags)} server flags known)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
