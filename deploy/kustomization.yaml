---
# kubectl apply -k deploy/   (first the Secret sigparam-store: docs/DEPLOY.md, "Kubernetes")
apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
namespace: sigparam
resources:
  - namespace.yaml
  - configmap.yaml
  - service.yaml
  - deployment.yaml
  - hpa.yaml
  - pdb.yaml
