# A Kubernetes Indexed Job that verifies the shipped batch (batches/shipped.toml) in 4 shards:
# pod k gets JOB_COMPLETION_INDEX=k from Kubernetes, and WORKCELL_SHARD_COUNT must equal
# `completions`. The image is assumed to hold the repository at /workcell with the release
# binary built (`cargo build --release`); replace it with your own. Each pod writes its shard's
# JUnit and JSON files to the shared volume; merge them afterwards with
#   workcell merge-junit verify-batch.xml /results/verify-shard-*.xml
# A pod's exit code is the worst of its entries (4 > 3 > 1 > 0); failed pods are not retried
# (backoffLimitPerIndex: 0), since a verification failure is deterministic.
apiVersion: batch/v1
kind: Job
metadata:
  name: workcell-verify-batch
spec:
  completionMode: Indexed
  completions: 4
  parallelism: 4
  backoffLimitPerIndex: 0
  maxFailedIndexes: 4
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: verify
          image: ghcr.io/example/workcell:latest
          workingDir: /workcell
          env:
            - name: WORKCELL_SHARD_COUNT
              value: "4"
          command: ["/bin/sh", "-c"]
          args:
            - >-
              ./target/release/workcell verify-batch batches/shipped.toml
              --junit /results/verify-shard-${JOB_COMPLETION_INDEX}.xml
              --json /results/verify-shard-${JOB_COMPLETION_INDEX}.json
          resources:
            requests:
              cpu: "2"
              memory: 1Gi
          volumeMounts:
            - name: results
              mountPath: /results
      volumes:
        - name: results
          persistentVolumeClaim:
            claimName: workcell-verify-results
