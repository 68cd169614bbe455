#!/usr/bin/env bash
# The scale-out deployment files parse and fit together (no cluster needed):
#   deploy/kubernetes/*.yaml  every document is valid YAML with apiVersion/kind/metadata.name; the
#     API Deployment runs `serve --workers 0` from the image on the container port the Service
#     targets, with readiness and liveness probes on /healthz; token and store URL come from the
#     Secret's keys; the worker Deployment runs `worker` with the store URL from the Secret and a
#     shutdown grace below its termination grace period; the HPA scales that Deployment on
#     gaitsynth_queue_length, a metric the server's /metrics really exports.
#   docker/compose.yaml  the scale-out profile: postgres:15, api (--workers 0) and worker services
#     on the store URL.
#   deploy/slurm/*.sbatch  shell syntax, a job array signal before the time limit.
# Registered with CTest: bash tests/scripts/deploy_manifests.sh <gaitsynth-binary> <source-dir>
set -uo pipefail
binary=$1 src=$2
py=/usr/bin/python3
if ! [ -x $py ] || ! $py -c 'import yaml' 2>/dev/null; then
  echo "SKIPPED: python3 with PyYAML is not installed (scripts/install-deps.sh installs python3-yaml)"
  exit 0
fi
failures=0
bash -n "$src/deploy/slurm/gaitsynth-workers.sbatch" && echo "ok    deploy/slurm/gaitsynth-workers.sbatch: shell syntax" ||
  { echo "FAIL  deploy/slurm/gaitsynth-workers.sbatch: shell syntax"; failures=$((failures + 1)); }
grep -q '^#SBATCH --signal=B:TERM@' "$src/deploy/slurm/gaitsynth-workers.sbatch" &&
  grep -q 'worker --store' "$src/deploy/slurm/gaitsynth-workers.sbatch" && echo "ok    slurm: worker on the store, SIGTERM before the time limit" ||
  { echo "FAIL  slurm: no --signal=B:TERM@ or no worker --store"; failures=$((failures + 1)); }
# the metric the HPA uses must be one the server exports
"$binary" serve --help >/dev/null 2>&1 || { echo "SKIPPED: the server is not in this binary"; exit 0; }
grep -rq '"gaitsynth_queue_length ' "$src/server" && metric_ok=1 || metric_ok=0
$py - "$src" "$metric_ok" <<'PY'
import glob, os, sys, yaml
src, metric_ok = sys.argv[1], sys.argv[2] == "1"
failures = 0
def check(cond, what):
    global failures
    print(("ok    " if cond else "FAIL  ") + what)
    failures += 0 if cond else 1
docs = {}
for path in sorted(glob.glob(os.path.join(src, "deploy/kubernetes/*.yaml"))):
    try:
        for d in yaml.safe_load_all(open(path)):
            if d is None: continue
            ok = all(k in d for k in ("apiVersion", "kind", "metadata")) and "name" in d["metadata"]
            check(ok, f"{os.path.basename(path)}: {d.get('kind')} {d.get('metadata', {}).get('name')} parses")
            docs[(d["kind"], d["metadata"]["name"])] = d
    except yaml.YAMLError as e:
        check(False, f"{path}: {e}")
secret = docs.get(("Secret", "gaitsynth"))
check(secret is not None and {"token", "store-url"} <= set((secret.get("stringData") or secret.get("data") or {}).keys()),
      "Secret gaitsynth has the keys token and store-url")
def container(kind, name):
    d = docs.get((kind, name))
    return d and d["spec"]["template"]["spec"]["containers"][0], d
def env_from_secret(c, var, key):
    for e in c.get("env", []):
        if e["name"] == var:
            ref = e.get("valueFrom", {}).get("secretKeyRef", {})
            return ref.get("name") == "gaitsynth" and ref.get("key") == key
    return False
api, api_d = container("Deployment", "gaitsynth-api")
check(api is not None, "Deployment gaitsynth-api exists")
if api:
    check(api["image"].startswith("gaitsynth:"), f"api image {api['image']}")
    check(api.get("args", [])[:1] == ["serve"] and "--workers" in api["args"] and api["args"][api["args"].index("--workers") + 1] == "0",
          f"api runs serve --workers 0: {api.get('args')}")
    ports = {p["name"]: p["containerPort"] for p in api.get("ports", [])}
    check(ports.get("http") == 8080, "api container port http = 8080 (the image's EXPOSE)")
    for probe in ("readinessProbe", "livenessProbe"):
        g = api.get(probe, {}).get("httpGet", {})
        check(g.get("path") == "/healthz" and g.get("port") in ("http", 8080), f"api {probe} on /healthz")
    check(env_from_secret(api, "GAITSYNTH_TOKEN", "token"), "api token from the Secret")
    check(env_from_secret(api, "GAITSYNTH_STORE", "store-url"), "api store URL from the Secret")
    labels = api_d["spec"]["template"]["metadata"]["labels"]
    svc = docs.get(("Service", "gaitsynth"))
    check(svc is not None and all(labels.get(k) == v for k, v in svc["spec"]["selector"].items()),
          "Service gaitsynth selects the API pods")
    check(svc is not None and svc["spec"]["ports"][0]["targetPort"] in ("http", 8080), "Service targets the http port")
w, w_d = container("Deployment", "gaitsynth-worker")
check(w is not None, "Deployment gaitsynth-worker exists")
if w:
    check(w["image"] == api["image"], "worker runs the same image")
    check(w.get("args", [])[:1] == ["worker"], f"worker runs `gaitsynth worker`: {w.get('args')}")
    check(env_from_secret(w, "GAITSYNTH_STORE", "store-url"), "worker store URL from the Secret")
    args = w.get("args", [])
    grace = float(args[args.index("--shutdown-grace") + 1]) if "--shutdown-grace" in args else 8
    check(grace < w_d["spec"]["template"]["spec"].get("terminationGracePeriodSeconds", 30),
          f"worker --shutdown-grace {grace} s below terminationGracePeriodSeconds")
hpa = next((d for (k, _), d in docs.items() if k == "HorizontalPodAutoscaler"), None)
check(hpa is not None and hpa["spec"]["scaleTargetRef"]["name"] == "gaitsynth-worker", "HPA scales gaitsynth-worker")
if hpa:
    names = [m.get("external", {}).get("metric", {}).get("name") for m in hpa["spec"]["metrics"]]
    check("gaitsynth_queue_length" in names and metric_ok, "HPA on gaitsynth_queue_length, which /metrics exports")
compose = yaml.safe_load(open(os.path.join(src, "docker/compose.yaml")))
s = compose["services"]
check(s.get("postgres", {}).get("image") == "postgres:15" and "scale-out" in s["postgres"].get("profiles", []),
      "compose: postgres:15 in the scale-out profile")
check(s.get("api", {}).get("command", [])[:3] == ["serve", "--workers", "0"] and "GAITSYNTH_STORE" in s["api"].get("environment", {}),
      "compose: api = serve --workers 0 on GAITSYNTH_STORE")
check(s.get("worker", {}).get("command", [])[:1] == ["worker"] and "GAITSYNTH_STORE" in s["worker"].get("environment", {}),
      "compose: worker service on GAITSYNTH_STORE")
check("ports" not in s.get("worker", {}) and "container_name" not in s.get("worker", {}),
      "compose: the worker publishes no port and has no fixed name (so --scale worker=N works)")
sys.exit(1 if failures else 0)
PY
rc=$?
exit $((rc || failures))
