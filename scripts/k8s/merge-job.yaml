# Merges the N task folders of morphgen-generate (generate-indexed-job.yaml) into one
# dataset, /data/RUN/dataset, then validates it. Apply it once
# `kubectl wait --for=condition=complete job/morphgen-generate` succeeded; SHARDS and RUN
# must match the generate Job. merge refuses (exit 2, nothing written) a missing,
# duplicate, incomplete or corrupt task folder or a non-empty output folder; it never
# writes into the task folders.
apiVersion: batch/v1
kind: Job
metadata:
  name: morphgen-merge
  labels:
    app: morphgen
spec:
  completions: 1
  parallelism: 1
  backoffLimit: 2
  template:
    metadata:
      labels:
        app: morphgen
        step: merge
    spec:
      restartPolicy: Never
      containers:
        - name: merge
          image: morphgen:latest
          command: ["/bin/sh", "-c"]
          args:
            - |
              set -eu
              set --
              i=0
              while [ "$i" -lt "$SHARDS" ]; do
                set -- "$@" "/data/$RUN/shard-$i"
                i=$((i + 1))
              done
              # A retried pod finds the dataset already published: only validate it.
              if [ ! -e "/data/$RUN/dataset/manifest.json" ]; then
                morphgen merge "$@" --out "/data/$RUN/dataset"
              fi
              morphgen validate "/data/$RUN/dataset"
          env:
            - name: SHARDS # N of the generate Job
              value: "16"
            - name: RUN
              value: "quickstart"
          resources:
            requests:
              cpu: "1"
              memory: 2Gi
          volumeMounts:
            - name: data
              mountPath: /data
      volumes:
        - name: data
          persistentVolumeClaim:
            claimName: morphgen-data
