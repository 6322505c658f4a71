# The merge step of a sharded ivg bake: once job/ivg-bake is complete,
#   kubectl apply -f deploy/kubernetes/merge-job.yaml
#   kubectl logs -f job/ivg-merge
# assembles /data/shards into /data/grids, the grid files one `ivg bake`
# writes. Progress of the bake before that:
#   kubectl run ivg-status --rm -it --restart=Never --image=registry.example.com/ivg:latest \
#     --overrides='{"spec":{"volumes":[{"name":"data","persistentVolumeClaim":{"claimName":"ivg-data"}}],"containers":[{"name":"s","image":"registry.example.com/ivg:latest","args":["merge","--status","/data/shards"],"volumeMounts":[{"name":"data","mountPath":"/data"}]}]}}'
apiVersion: batch/v1
kind: Job
metadata:
  name: ivg-merge
  labels:
    app.kubernetes.io/name: ivg
    app.kubernetes.io/component: merge
spec:
  completions: 1
  backoffLimit: 2
  template:
    metadata:
      labels:
        app.kubernetes.io/name: ivg
        app.kubernetes.io/component: merge
    spec:
      restartPolicy: OnFailure
      containers:
        - name: merge
          image: registry.example.com/ivg:latest
          args: ["merge", "/data/shards", "-o", "/data/grids"]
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
            claimName: ivg-data
