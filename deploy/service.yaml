---
# Headless Service: DNS returns every ready pod's IP (A records), so gRPC clients can balance
# client-side (round_robin over dns:///sigparam.sigparam.svc.cluster.local:50051), and each pod keeps
# a stable name sigparam-N.sigparam.sigparam.svc.cluster.local (a job must stay on the replica
# that accepted it: docs/DEPLOY.md, "Several nodes").
apiVersion: v1
kind: Service
metadata:
  name: sigparam
  namespace: sigparam
  labels:
    app.kubernetes.io/name: sigparam-server
spec:
  clusterIP: None
  selector:
    app.kubernetes.io/name: sigparam-server
  ports:
    - name: grpc
      port: 50051
      targetPort: grpc
      protocol: TCP
      appProtocol: kubernetes.io/h2c
    - name: metrics
      port: 9090
      targetPort: metrics
      protocol: TCP
