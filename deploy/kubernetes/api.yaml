# The API front end: any number of replicas behind the Service, none of them running jobs
# (--workers 0); every replica reads and writes the same PostgreSQL store, so a client may land on
# any of them (SSE included: progress comes from the store, woken by LISTEN/NOTIFY).
apiVersion: apps/v1
kind: Deployment
metadata:
  name: gaitsynth-api
  labels: {app.kubernetes.io/name: gaitsynth, app.kubernetes.io/component: api}
spec:
  replicas: 2
  selector:
    matchLabels: {app.kubernetes.io/name: gaitsynth, app.kubernetes.io/component: api}
  template:
    metadata:
      labels: {app.kubernetes.io/name: gaitsynth, app.kubernetes.io/component: api}
    spec:
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
      terminationGracePeriodSeconds: 30
      containers:
        - name: api
          image: gaitsynth:latest
          args: ["serve", "--workers", "0"]
          ports:
            - name: http
              containerPort: 8080
          env:
            - name: GAITSYNTH_TOKEN
              valueFrom: {secretKeyRef: {name: gaitsynth, key: token}}
            - name: GAITSYNTH_STORE
              valueFrom: {secretKeyRef: {name: gaitsynth, key: store-url}}
            - name: GAITSYNTH_QUEUE_LENGTH
              value: "100000"
          readinessProbe:
            httpGet: {path: /healthz, port: http}
            periodSeconds: 5
          livenessProbe:
            httpGet: {path: /healthz, port: http}
            periodSeconds: 20
            failureThreshold: 3
          resources:
            requests: {cpu: 250m, memory: 256Mi}
            limits: {memory: 1Gi}
          securityContext:
            readOnlyRootFilesystem: true
            allowPrivilegeEscalation: false
            capabilities: {drop: ["ALL"]}
          volumeMounts:
            - {name: tmp, mountPath: /tmp}
      volumes:
        - name: tmp
          emptyDir: {sizeLimit: 64Mi}
---
apiVersion: v1
kind: Service
metadata:
  name: gaitsynth
  labels: {app.kubernetes.io/name: gaitsynth}
spec:
  selector: {app.kubernetes.io/name: gaitsynth, app.kubernetes.io/component: api}
  ports:
    - name: http
      port: 80
      targetPort: http
