# A Kubernetes Indexed Job over a list of meshes: task i runs `lapmesh-batch-item i LIST OUT`
# (scripts/batch_item.sh in the image) on the volume that holds the meshes, meshes.txt and the
# results. Set completions to the number of lines of meshes.txt:
#   kubectl apply -f docker/k8s-indexed-job.yaml
apiVersion: batch/v1
kind: Job
metadata:
  name: lapmesh-batch
spec:
  completionMode: Indexed
  completions: 1000
  parallelism: 20
  backoffLimit: 50
  template:
    spec:
      restartPolicy: Never
      securityContext:
        runAsUser: 10001
        runAsNonRoot: true
        fsGroup: 10001
      containers:
        - name: item
          image: lapmesh:latest
          command: ["lapmesh-batch-item"]
          args: ["$(JOB_COMPLETION_INDEX)", "/work/meshes.txt", "/work/results"]
          env:
            - { name: LAPMESH, value: /usr/local/bin/lapmesh }
            - { name: LAPMESH_K, value: "100" }
            - { name: LAPMESH_LOWPASS, value: "50" }
            - { name: OMP_NUM_THREADS, value: "2" }
          resources:
            requests: { cpu: "2", memory: 4Gi }
            limits: { memory: 4Gi }
          volumeMounts:
            - { name: work, mountPath: /work }
      volumes:
        - name: work
          persistentVolumeClaim:
            claimName: lapmesh-batch
