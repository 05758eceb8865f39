# flightbench nightly campaign as a Kubernetes Indexed Job: 8 pods, each runs one shard.
#
# Each pod reads its shard from JOB_COMPLETION_INDEX (set by Kubernetes for Indexed Jobs) and
# the shard count from --shard-count (keep it equal to .spec.completions). The shard
# directories land on a shared volume; merge them afterwards with
#
#   flightbench campaign merge /results/nightly/shard-* --out /results/nightly/merged
#
# Build the image from the repository root with deploy/Dockerfile (any image with the
# `flightbench` binary on PATH works):
#   docker build -f deploy/Dockerfile --build-arg REVISION="$(git rev-parse HEAD)" \
#       -t registry.example.org/flightbench:latest .
apiVersion: batch/v1
kind: Job
metadata:
  name: flightbench-nightly
spec:
  completionMode: Indexed
  completions: 8
  parallelism: 8
  backoffLimitPerIndex: 2
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: campaign
          image: registry.example.org/flightbench:latest
          command: ["/bin/sh", "-c"]
          # exec: flightbench replaces the shell as the container's process, so the SIGTERM of an
          # eviction or deletion reaches it (it finishes the runs in flight and marks its manifest
          # interrupted). --resume: a retried pod continues its shard instead of starting over.
          args:
            - >-
              exec flightbench campaign run
              --shard-count 8
              --threads 2
              --out /results/nightly/shard-${JOB_COMPLETION_INDEX}
              --resume
          resources:
            requests:
              cpu: "2"
              memory: 256Mi
            limits:
              cpu: "2"
              memory: 512Mi
          volumeMounts:
            - name: results
              mountPath: /results
      volumes:
        - name: results
          persistentVolumeClaim:
            claimName: flightbench-results
