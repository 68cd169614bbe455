# The two secrets of a deployment: the bearer token of the API and the PostgreSQL URL (with its
# password). Create it from the command line rather than committing real values:
#   kubectl create secret generic gaitsynth \
#     --from-literal=token="$(head -c 24 /dev/urandom | base64)" \
#     --from-literal=store-url='postgresql://gaitsynth:PASSWORD@db.example.internal:5432/gaitsynth?sslmode=require'
apiVersion: v1
kind: Secret
metadata:
  name: gaitsynth
type: Opaque
stringData:
  token: "replace-me-with-8-to-256-printable-characters"
  store-url: "postgresql://gaitsynth:replace-me@postgres.example.internal:5432/gaitsynth"
