---
# Local bake farm: two sigparam-server replicas, each with its own data volume (its own SQLite queue
# and blob store; see docs/DEPLOY.md). From the repository root:
#   docker compose -f docker/compose.yml up -d --build
#   sigparam health --server 127.0.0.1:50051 && sigparam health --server 127.0.0.1:50052
# A job (upload, submit, watch, fetch) must stay on the replica that accepted it.
x-sigparam: &sigparam
  image: sigparam-server:latest
  build:
    context: ..
    dockerfile: docker/Dockerfile
  restart: unless-stopped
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
  user: "10001:10001"
  cap_drop: [ALL]
  security_opt: ["no-new-privileges:true"]

services:
  sigparam-a:
    <<: *sigparam
    ports:
      - "50051:50051"
      - "9091:9090"
    volumes:
      - sigparam-a-data:/data

  sigparam-b:
    <<: *sigparam
    ports:
      - "50052:50051"
      - "9092:9090"
    volumes:
      - sigparam-b-data:/data

volumes:
  sigparam-a-data: {}
  sigparam-b-data: {}
