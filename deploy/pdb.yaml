---
# Voluntary disruptions (node drains, upgrades) take at most one replica at a time; the one that
# goes drains its running jobs for --drain-seconds and gives the rest back to the shared queue.
apiVersion: policy/v1
kind: PodDisruptionBudget
metadata:
  name: sigparam
  namespace: sigparam
  labels:
    app.kubernetes.io/name: sigparam-server
spec:
  maxUnavailable: 1
  selector:
    matchLabels:
      app.kubernetes.io/name: sigparam-server
