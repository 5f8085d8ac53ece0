---
# sigparam-server replicas of one farm. A Deployment: the replicas are interchangeable, because
# every job, lease, attempt and blob lives in the shared PostgreSQL store (--store, from the Secret
# sigparam-store), so any replica answers any RPC about any job, a replica that dies loses nothing
# (its leases expire and the others run its jobs again) and scaling down strands nothing
# (docs/DEPLOY.md, "Kubernetes"). No volume holds state: /data is an emptyDir for the image's
# WORKDIR only.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: sigparam
  namespace: sigparam
  labels:
    app.kubernetes.io/name: sigparam-server
spec:
  replicas: 3
  # A replaced pod drains (--drain-seconds) and gives its unfinished jobs back to the queue, so a
  # rolling update may take one pod at a time away and add one.
  strategy:
    type: RollingUpdate
    rollingUpdate:
      maxSurge: 1
      maxUnavailable: 1
  selector:
    matchLabels:
      app.kubernetes.io/name: sigparam-server
  template:
    metadata:
      labels:
        app.kubernetes.io/name: sigparam-server
      annotations:
        prometheus.io/scrape: "true"
        prometheus.io/port: "9090"
        prometheus.io/path: /metrics
    spec:
      # SIGTERM -> readiness NOT_SERVING, no new claims, running jobs get --drain-seconds (30),
      # then they go back to the queue for another replica, RPCs get 2 s, exit 0.
      terminationGracePeriodSeconds: 60
      automountServiceAccountToken: false
      enableServiceLinks: false
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        fsGroup: 10001
        seccompProfile:
          type: RuntimeDefault
      topologySpreadConstraints:
        - maxSkew: 1
          topologyKey: kubernetes.io/hostname
          whenUnsatisfiable: ScheduleAnyway
          labelSelector:
            matchLabels:
              app.kubernetes.io/name: sigparam-server
      containers:
        - name: sigparam-server
          image: sigparam-server:0.1.0
          imagePullPolicy: IfNotPresent
          # The image's ENTRYPOINT is sigparam-server --listen 0.0.0.0:50051 --data-dir /data; these
          # args replace its CMD. Values come from the ConfigMap sigparam-limits; the store's URL
          # reaches the server as the environment variable SIGPARAM_STORE (the --store flag's
          # fallback), so that it never appears in the pod spec or the process's arguments.
          args:
            - --replica-id
            - $(POD_NAME)
            - --workers
            - $(SIGPARAM_WORKERS)
            - --queue-size
            - $(SIGPARAM_QUEUE_SIZE)
            - --max-jobs-per-client
            - $(SIGPARAM_MAX_JOBS_PER_CLIENT)
            - --max-blob-bytes
            - $(SIGPARAM_MAX_BLOB_BYTES)
            - --max-faces
            - $(SIGPARAM_MAX_FACES)
            - --max-texture-size
            - $(SIGPARAM_MAX_TEXTURE_SIZE)
            - --max-job-seconds
            - $(SIGPARAM_MAX_JOB_SECONDS)
            - --max-attempts
            - $(SIGPARAM_MAX_ATTEMPTS)
            - --lease-seconds
            - $(SIGPARAM_LEASE_SECONDS)
            - --reaper-seconds
            - $(SIGPARAM_REAPER_SECONDS)
            - --retry-backoff-seconds
            - $(SIGPARAM_RETRY_BACKOFF_SECONDS)
            - --job-retention-seconds
            - $(SIGPARAM_JOB_RETENTION_SECONDS)
            - --blob-retention-seconds
            - $(SIGPARAM_BLOB_RETENTION_SECONDS)
            - --store-pool-size
            - $(SIGPARAM_STORE_POOL_SIZE)
            - --heartbeat-seconds
            - $(SIGPARAM_HEARTBEAT_SECONDS)
            - --drain-seconds
            - $(SIGPARAM_DRAIN_SECONDS)
            - --log-level
            - $(SIGPARAM_LOG_LEVEL)
            - --metrics-port
            - "9090"
          envFrom:
            - configMapRef:
                name: sigparam-limits
          env:
            - name: POD_NAME
              valueFrom:
                fieldRef:
                  fieldPath: metadata.name
            # postgres://USER@HOST:PORT/DB of the managed PostgreSQL
            # (docs/DEPLOY.md, "PostgreSQL in production").
            - name: SIGPARAM_STORE
              valueFrom:
                secretKeyRef:
                  name: sigparam-store
                  key: url
            # libpq reads the password from PGPASSWORD (it may also be in the URL).
            - name: PGPASSWORD
              valueFrom:
                secretKeyRef:
                  name: sigparam-store
                  key: password
                  optional: true
          ports:
            - name: grpc
              containerPort: 50051
              protocol: TCP
            - name: metrics
              containerPort: 9090
              protocol: TCP
          # Native gRPC probes (grpc.health.v1). Startup and liveness ask the service "liveness"
          # (the process serves RPCs), so that a database outage never restarts a pod; readiness
          # asks "" (the store answers and the pod does not drain), so that a pod without its
          # database, or draining, takes no traffic and comes back by itself. They speak plaintext:
          # with --tls-cert use the exec probes of docs/DEPLOY.md, "TLS".
          startupProbe:
            grpc:
              port: 50051
              service: liveness
            periodSeconds: 2
            failureThreshold: 30
          readinessProbe:
            grpc:
              port: 50051
            periodSeconds: 5
            failureThreshold: 1
          # periodSeconds x failureThreshold (60 s) exceeds --drain-seconds (checked by tests/deploy).
          livenessProbe:
            grpc:
              port: 50051
              service: liveness
            periodSeconds: 10
            timeoutSeconds: 5
            failureThreshold: 6
          # Sized in docs/DEPLOY.md, "Sizing": one core per worker; a job's peak RSS is about
          # 85 MB + 52 bytes per texel (fandisk, measured), ~1 GB at --max-texture-size 4096.
          resources:
            requests:
              cpu: "2"
              memory: 2Gi
            limits:
              cpu: "2"
              memory: 3Gi
          securityContext:
            runAsNonRoot: true
            runAsUser: 10001
            runAsGroup: 10001
            readOnlyRootFilesystem: true
            allowPrivilegeEscalation: false
            capabilities:
              drop: [ALL]
          volumeMounts:
            - name: data
              mountPath: /data
      volumes:
        # Nothing is kept here with the PostgreSQL store: a writable WORKDIR for the image only.
        - name: data
          emptyDir:
            sizeLimit: 64Mi
