---
# One address for the farm: any replica answers any RPC about any job (the store is shared), so
# clients may connect to whichever pod the Service picks, and a gRPC-aware balancer may spread
# single RPCs over replicas (docs/DEPLOY.md, "Clients").
apiVersion: v1
kind: Service
metadata:
  name: sigparam
  namespace: sigparam
  labels:
    app.kubernetes.io/name: sigparam-server
spec:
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
