---
# Limits of every replica. The server takes flags only: the Deployment loads these keys as
# environment variables (envFrom) and passes them as `args:` ("--workers", "$(SIGPARAM_WORKERS)").
# What each limit protects against: docs/DEPLOY.md, "Limits". The store's URL is not here: it is in
# the Secret sigparam-store.
apiVersion: v1
kind: ConfigMap
metadata:
  name: sigparam-limits
  namespace: sigparam
  labels:
    app.kubernetes.io/name: sigparam-server
data:
  # Jobs running at once; a job runs one bake thread (options.threads defaults to 1), so one per
  # core of the CPU request/limit.
  SIGPARAM_WORKERS: "2"
  # Queued jobs of the whole farm (the store counts them), and unfinished jobs per identity.
  SIGPARAM_QUEUE_SIZE: "64"
  SIGPARAM_MAX_JOBS_PER_CLIENT: "16"
  SIGPARAM_MAX_BLOB_BYTES: "268435456"
  SIGPARAM_MAX_FACES: "2000000"
  # A 4096² bake peaks near 1 GB RSS, 8192² near 3.5 GB: keep it in line with the memory limit.
  SIGPARAM_MAX_TEXTURE_SIZE: "4096"
  SIGPARAM_MAX_JOB_SECONDS: "1800"
  SIGPARAM_MAX_ATTEMPTS: "3"
  # A replica that dies: its jobs run again on the others within lease + reaper + backoff.
  SIGPARAM_LEASE_SECONDS: "30"
  SIGPARAM_REAPER_SECONDS: "5"
  SIGPARAM_RETRY_BACKOFF_SECONDS: "2"
  # FAILED jobs (with every attempt's error) and the rest are kept a week; unused blobs a day.
  SIGPARAM_JOB_RETENTION_SECONDS: "604800"
  SIGPARAM_BLOB_RETENTION_SECONDS: "86400"
  # PostgreSQL connections per replica (+1 for LISTEN); 0 = workers + io threads + 3 (= 9 here).
  SIGPARAM_STORE_POOL_SIZE: "0"
  SIGPARAM_HEARTBEAT_SECONDS: "5"
  # terminationGracePeriodSeconds in deployment.yaml must exceed this (checked by tests/deploy).
  SIGPARAM_DRAIN_SECONDS: "30"
  SIGPARAM_LOG_LEVEL: "info"
