---
# Limits of every replica. The server takes flags only: the StatefulSet loads these keys as
# environment variables (envFrom) and passes them as `args:` ("--workers", "$(SIGPARAM_WORKERS)").
# What each limit protects against: docs/DEPLOY.md, "Limits".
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
  SIGPARAM_QUEUE_SIZE: "64"
  SIGPARAM_MAX_JOBS_PER_CLIENT: "16"
  SIGPARAM_MAX_BLOB_BYTES: "268435456"
  SIGPARAM_MAX_FACES: "2000000"
  # A 4096² bake peaks near 1 GB RSS, 8192² near 3.5 GB: keep it in line with the memory limit.
  SIGPARAM_MAX_TEXTURE_SIZE: "4096"
  SIGPARAM_MAX_JOB_SECONDS: "1800"
  SIGPARAM_MAX_ATTEMPTS: "3"
  SIGPARAM_HEARTBEAT_SECONDS: "5"
  # terminationGracePeriodSeconds in statefulset.yaml must exceed this (checked by tests/deploy).
  SIGPARAM_DRAIN_SECONDS: "30"
  SIGPARAM_LOG_LEVEL: "info"
