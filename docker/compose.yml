---
# Local bake farm: three interchangeable sigparam-server replicas on one PostgreSQL (Debian's
# postgresql-15, docker/postgres). Any replica answers any RPC about any job. From the
# repository root:
#   docker compose -f docker/compose.yml up -d --build
#   sigparam health --server 127.0.0.1:50051 && sigparam health --server 127.0.0.1:50052
# The password below is for this local farm only; with a managed PostgreSQL the URL and password
# come from a secret store (docs/DEPLOY.md).
x-sigparam: &sigparam
  image: sigparam-server:latest
  build:
    context: ..
    dockerfile: docker/Dockerfile
  restart: unless-stopped
  depends_on:
    postgres:
      condition: service_healthy
  environment:
    # The --store flag's fallback; libpq reads PGPASSWORD.
    SIGPARAM_STORE: postgres://sigparam@postgres:5432/sigparam
    PGPASSWORD: sigparam-local-only
  # Replaces the image's CMD; the ENTRYPOINT keeps --listen 0.0.0.0:50051 --data-dir /data.
  command:
    - --workers
    - "2"
    - --queue-size
    - "64"
    - --max-jobs-per-client
    - "16"
    - --max-faces
    - "2000000"
    - --max-texture-size
    - "4096"
    - --max-job-seconds
    - "1800"
    - --lease-seconds
    - "30"
    - --drain-seconds
    - "30"
    - --metrics-port
    - "9090"
    - --log-level
    - info
  # SIGTERM starts the drain (--drain-seconds 30); give it that plus the 2 s RPC shutdown and slack
  # before the engine sends SIGKILL.
  stop_signal: SIGTERM
  stop_grace_period: 45s
  healthcheck:
    test: ["CMD", "/usr/local/bin/sigparam", "health", "--server", "127.0.0.1:50051"]
    interval: 10s
    timeout: 5s
    retries: 3
    start_period: 20s
  read_only: true
  # Nothing is kept in /data with the PostgreSQL store.
  tmpfs:
    - /data
  user: "10001:10001"
  cap_drop: [ALL]
  security_opt: ["no-new-privileges:true"]

services:
  postgres:
    build:
      context: postgres
    restart: unless-stopped
    environment:
      POSTGRES_USER: sigparam
      POSTGRES_PASSWORD: sigparam-local-only
      POSTGRES_DB: sigparam
    volumes:
      - sigparam-postgres:/var/lib/postgresql/data
    healthcheck:
      test: ["CMD", "/usr/lib/postgresql/15/bin/pg_isready", "-h", "127.0.0.1", "-U", "sigparam"]
      interval: 5s
      timeout: 5s
      retries: 12
    stop_grace_period: 30s

  sigparam-a:
    <<: *sigparam
    ports:
      - "50051:50051"
      - "9091:9090"

  sigparam-b:
    <<: *sigparam
    ports:
      - "50052:50051"
      - "9092:9090"

  sigparam-c:
    <<: *sigparam
    ports:
      - "50053:50051"
      - "9093:9090"

volumes:
  sigparam-postgres: {}
