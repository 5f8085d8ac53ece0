---
# Scales on the farm's queue and on CPU, whichever asks for more replicas.
#  - sigparam_queue_depth: jobs waiting in the shared store. Every replica reports the same value
#    (it counts the whole store), so it is an External metric (Prometheus Adapter rule in
#    docs/DEPLOY.md, "Autoscaling") and the target is per replica: 4 waiting jobs each.
#  - CPU: a running bake keeps one core busy per worker.
# Scale-down strands nothing (a removed replica drains and gives its running jobs back to the
# queue), so it only waits out short dips.
apiVersion: autoscaling/v2
kind: HorizontalPodAutoscaler
metadata:
  name: sigparam
  namespace: sigparam
  labels:
    app.kubernetes.io/name: sigparam-server
spec:
  scaleTargetRef:
    apiVersion: apps/v1
    kind: Deployment
    name: sigparam
  minReplicas: 2
  maxReplicas: 12
  metrics:
    - type: External
      external:
        metric:
          name: sigparam_queue_depth
        target:
          type: AverageValue
          averageValue: "4"
    - type: Resource
      resource:
        name: cpu
        target:
          type: Utilization
          averageUtilization: 70
  behavior:
    scaleUp:
      stabilizationWindowSeconds: 30
      policies:
        - type: Pods
          value: 4
          periodSeconds: 60
    scaleDown:
      stabilizationWindowSeconds: 300
      policies:
        - type: Pods
          value: 2
          periodSeconds: 120
