---
# sigparam-server replicas. A StatefulSet rather than a Deployment: each replica's job queue and blob
# store is an embedded SQLite database plus files on its own volume (a shared PostgreSQL store is not
# implemented), so every pod needs its own PersistentVolumeClaim (volumeClaimTemplates) that follows
# it across restarts and reschedules, and a stable DNS name so clients can come back to the replica
# that holds their job (docs/DEPLOY.md, "Kubernetes").
apiVersion: apps/v1
kind: StatefulSet
metadata:
  name: sigparam
  namespace: sigparam
  labels:
    app.kubernetes.io/name: sigparam-server
spec:
  serviceName: sigparam
  replicas: 2
  # Replicas are independent: start and stop them in parallel, not in ordinal order.
  podManagementPolicy: Parallel
  updateStrategy:
    type: RollingUpdate
  # Keep a replica's volume (and its queued jobs) when it is scaled away or the set is deleted.
  persistentVolumeClaimRetentionPolicy:
    whenScaled: Retain
    whenDeleted: Retain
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
      # SIGTERM -> health NOT_SERVING, no new jobs, running jobs get --drain-seconds (30), then they
      # are stopped and left QUEUED, RPCs get 2 s, exit 0. The grace period covers all of it.
      terminationGracePeriodSeconds: 60
      automountServiceAccountToken: false
      enableServiceLinks: false
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        fsGroup: 10001
        fsGroupChangePolicy: OnRootMismatch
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
          # args replace its CMD. Values come from the ConfigMap sigparam-limits.
          args:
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
          ports:
            - name: grpc
              containerPort: 50051
              protocol: TCP
            - name: metrics
              containerPort: 9090
              protocol: TCP
          # Native gRPC probes (grpc.health.v1, overall service ""). They speak plaintext: with
          # --tls-cert use the exec probe of docs/DEPLOY.md, "TLS".
          startupProbe:
            grpc:
              port: 50051
            periodSeconds: 2
            failureThreshold: 60
          readinessProbe:
            grpc:
              port: 50051
            periodSeconds: 5
            failureThreshold: 1
          # NOT_SERVING during the drain must not get the pod killed: periodSeconds x
          # failureThreshold (60 s) exceeds --drain-seconds (checked by tests/deploy).
          livenessProbe:
            grpc:
              port: 50051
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
  volumeClaimTemplates:
    - metadata:
        name: data
        labels:
          app.kubernetes.io/name: sigparam-server
      spec:
        accessModes: [ReadWriteOnce]
        resources:
          requests:
            storage: 20Gi
