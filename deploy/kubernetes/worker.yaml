# Workers: stateless, one optimization thread each; they only need the store URL. Kubernetes
# sends SIGTERM on scale-down: the worker stops claiming, lets its job finish within
# --shutdown-grace (kept below terminationGracePeriodSeconds), else hands it back to the queue.
# A worker killed outright (node lost) loses nothing: its lease expires and another takes the job.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: gaitsynth-worker
  labels: {app.kubernetes.io/name: gaitsynth, app.kubernetes.io/component: worker}
spec:
  replicas: 4
  selector:
    matchLabels: {app.kubernetes.io/name: gaitsynth, app.kubernetes.io/component: worker}
  template:
    metadata:
      labels: {app.kubernetes.io/name: gaitsynth, app.kubernetes.io/component: worker}
    spec:
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
      terminationGracePeriodSeconds: 60
      containers:
        - name: worker
          image: gaitsynth:latest
          args: ["worker", "--threads", "1", "--lease", "30", "--shutdown-grace", "45"]
          env:
            - name: GAITSYNTH_STORE
              valueFrom: {secretKeyRef: {name: gaitsynth, key: store-url}}
          # a worker serves no HTTP: alive while its process is (it exits on a fatal store error)
          livenessProbe:
            exec: {command: ["/bin/sh", "-c", "kill -0 1"]}
            periodSeconds: 30
          resources:
            requests: {cpu: "1", memory: 256Mi}
            limits: {cpu: "1", memory: 1Gi}
          securityContext:
            readOnlyRootFilesystem: true
            allowPrivilegeEscalation: false
            capabilities: {drop: ["ALL"]}
