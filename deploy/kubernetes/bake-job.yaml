# A sharded ivg bake as a Kubernetes Indexed Job: N pods, the pod with
# completion index i bakes shard i+1 of N into /data/shards. Change the three
# 4s together (completions, parallelism, auto/4) to pick N. The volume
# `ivg-data` (ReadWriteMany, see pvc.yaml) holds the scene with its assets and
# receives the shards; `--resume` lets a restarted pod continue from its
# checkpoint. Then merge (merge-job.yaml):
#
#   kubectl apply -f deploy/kubernetes/pvc.yaml
#   kubectl apply -f deploy/kubernetes/bake-job.yaml
#   kubectl wait --for=condition=complete job/ivg-bake --timeout=24h
#   kubectl apply -f deploy/kubernetes/merge-job.yaml
apiVersion: batch/v1
kind: Job
metadata:
  name: ivg-bake
  labels:
    app.kubernetes.io/name: ivg
    app.kubernetes.io/component: bake
spec:
  completionMode: Indexed
  completions: 4
  parallelism: 4
  backoffLimit: 12
  template:
    metadata:
      labels:
        app.kubernetes.io/name: ivg
        app.kubernetes.io/component: bake
    spec:
      restartPolicy: OnFailure
      containers:
        - name: bake
          # The image built from deploy/Containerfile and pushed to your registry.
          image: registry.example.com/ivg:latest
          args: ["bake", "/data/scene/scene.toml", "--shard", "auto/4",
                 "-o", "/data/shards", "--resume"]
          env:
            # Kubernetes sets it in Indexed Jobs since 1.22; stated for older clusters.
            - name: JOB_COMPLETION_INDEX
              valueFrom:
                fieldRef:
                  fieldPath: metadata.annotations['batch.kubernetes.io/job-completion-index']
          resources:
            requests:
              cpu: "8"
              memory: 4Gi
          volumeMounts:
            - name: data
              mountPath: /data
      volumes:
        - name: data
          persistentVolumeClaim:
            claimName: ivg-data
