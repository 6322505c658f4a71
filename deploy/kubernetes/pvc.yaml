# The shared volume of a sharded bake: the scene and its assets in
# /data/scene, the shards in /data/shards, the merged grids in /data/grids.
# Every bake pod mounts it at once, so it must be ReadWriteMany (NFS, CephFS,
# a cloud file store); set storageClassName to such a class of your cluster.
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: ivg-data
  labels:
    app.kubernetes.io/name: ivg
spec:
  accessModes: ["ReadWriteMany"]
  resources:
    requests:
      storage: 20Gi
