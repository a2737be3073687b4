# A cluster run on Kubernetes: an Indexed Job of N pods, pod I running
# `morphgen generate CAMPAIGN --out /data/RUN/shard-I --shard I/N --resume` on a shared
# ReadWriteMany volume; then merge-job.yaml merges the N folders into /data/RUN/dataset.
#
#   kubectl create configmap morphgen-campaign --from-file=campaign.toml=configs/quickstart.toml
#   kubectl apply -f scripts/k8s/generate-indexed-job.yaml
#   kubectl wait --for=condition=complete job/morphgen-generate --timeout=24h
#   kubectl apply -f scripts/k8s/merge-job.yaml
#   kubectl wait --for=condition=complete job/morphgen-merge --timeout=2h
#
# To change N, edit `completions` and SHARDS together (and SHARDS in merge-job.yaml).
# Kubernetes sets JOB_COMPLETION_INDEX (0..N-1) in every pod of an Indexed Job. A pod
# that fails or is evicted is retried with the same index and resumes its folder (every
# finished shard is reused), so retries are safe. `image` must hold the morphgen binary
# on PATH and a POSIX shell.
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: morphgen-data
spec:
  accessModes: ["ReadWriteMany"]
  resources:
    requests:
      storage: 50Gi
---
apiVersion: batch/v1
kind: Job
metadata:
  name: morphgen-generate
  labels:
    app: morphgen
spec:
  completionMode: Indexed
  completions: 16
  parallelism: 8
  # Retries per index (Kubernetes 1.29+; older clusters: use backoffLimit for the job).
  backoffLimitPerIndex: 3
  maxFailedIndexes: 0
  template:
    metadata:
      labels:
        app: morphgen
        step: generate
    spec:
      restartPolicy: Never
      containers:
        - name: generate
          image: morphgen:latest
          command: ["/bin/sh", "-c"]
          args:
            - |
              set -eu
              I="$JOB_COMPLETION_INDEX"
              DIR="/data/$RUN/shard-$I"
              # A pod killed before its first manifest leaves only generate's own
              # leftovers, which `generate --resume` refuses: clear exactly those.
              if [ -d "$DIR" ] && [ ! -e "$DIR/manifest.json" ]; then
                rm -f "$DIR/campaign.toml" "$DIR/campaign.tmp" "$DIR/manifest.tmp" "$DIR/.write-probe" "$DIR"/shards/*.tmp
                rmdir "$DIR/shards" 2>/dev/null || true
              fi
              mkdir -p "/data/$RUN"
              exec morphgen generate /campaign/campaign.toml --out "$DIR" --shard "$I/$SHARDS" \
                --resume --threads "$THREADS" --quiet
          env:
            - name: SHARDS # N: must equal spec.completions
              value: "16"
            - name: THREADS # worker threads: match the CPU request
              value: "4"
            - name: RUN # folder of this run on the shared volume
              value: "quickstart"
          resources:
            requests:
              cpu: "4"
              memory: 4Gi
            limits:
              memory: 8Gi
          volumeMounts:
            - name: data
              mountPath: /data
            - name: campaign
              mountPath: /campaign
              readOnly: true
      volumes:
        - name: data
          persistentVolumeClaim:
            claimName: morphgen-data
        - name: campaign
          configMap:
            name: morphgen-campaign
