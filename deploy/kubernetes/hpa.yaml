# An example: scale the workers on the queue length that the API reports on /metrics
# (gaitsynth_queue_length, jobs waiting for a worker). Needs a metrics adapter that exposes it as
# an external metric (e.g. prometheus-adapter with a rule for gaitsynth_queue_length; KEDA's
# postgresql scaler can count `SELECT count(*) FROM jobs WHERE status = 'queued'` instead).
# Aim: about 20 queued jobs per worker; scale down slowly (a stopping worker hands its job back).
apiVersion: autoscaling/v2
kind: HorizontalPodAutoscaler
metadata:
  name: gaitsynth-worker
spec:
  scaleTargetRef:
    apiVersion: apps/v1
    kind: Deployment
    name: gaitsynth-worker
  minReplicas: 1
  maxReplicas: 100
  metrics:
    - type: External
      external:
        metric:
          name: gaitsynth_queue_length
        target:
          type: AverageValue
          averageValue: "20"
  behavior:
    scaleDown:
      stabilizationWindowSeconds: 300
