---
# Scales on CPU: a running bake keeps one core busy per worker, so CPU utilisation of the request
# tracks running jobs / workers. Scale-down is slow: a removed replica's queued jobs wait on its
# PersistentVolumeClaim until that ordinal is scheduled again (docs/DEPLOY.md, "Autoscaling").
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
    kind: StatefulSet
    name: sigparam
  minReplicas: 2
  maxReplicas: 8
  metrics:
    - type: Resource
      resource:
        name: cpu
        target:
          type: Utilization
          averageUtilization: 70
  behavior:
    scaleUp:
      stabilizationWindowSeconds: 60
      policies:
        - type: Pods
          value: 2
          periodSeconds: 60
    scaleDown:
      stabilizationWindowSeconds: 900
      policies:
        - type: Pods
          value: 1
          periodSeconds: 300
