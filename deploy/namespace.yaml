---
apiVersion: v1
kind: Namespace
metadata:
  name: sigparam
  labels:
    app.kubernetes.io/part-of: sigparam
    # The pods satisfy the "restricted" Pod Security Standard (non-root, no privilege escalation,
    # all capabilities dropped, RuntimeDefault seccomp).
    pod-security.kubernetes.io/enforce: restricted
