# shaftslam on Kubernetes: three replicas sharing one Redis.
#   kubectl apply -f deploy/kubernetes.yaml
# The image is the Dockerfile's (docker build -t shaftslam:0.8.2 .); push it to your registry
# and put that name in `image:` below. Not runnable on the development machines or in CI (no
# cluster, no container engine there); see deploy/README.md for what is tested instead.
---
apiVersion: apps/v1
kind: Deployment
metadata:
  name: shaftslam
  labels: {app.kubernetes.io/name: shaftslam}
spec:
  replicas: 3
  selector:
    matchLabels: {app.kubernetes.io/name: shaftslam}
  strategy:
    type: RollingUpdate
    rollingUpdate: {maxUnavailable: 0, maxSurge: 1}
  template:
    metadata:
      labels: {app.kubernetes.io/name: shaftslam}
    spec:
      # Above server.shutdown_grace_s (30 s) plus the preStop pause: in-flight requests finish.
      terminationGracePeriodSeconds: 45
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        fsGroup: 10001
        seccompProfile: {type: RuntimeDefault}
      containers:
        - name: shaftslam
          image: shaftslam:0.8.2
          imagePullPolicy: IfNotPresent
          ports:
            - {name: http, containerPort: 8080}
          env:
            - {name: SHAFTSLAM__REDIS__URL, value: "redis://redis:6379/0"}
            - {name: SHAFTSLAM__LOG__FORMAT, value: json}
            # Finished jobs' results, well below Redis' maxmemory (1gb): room for the cache.
            - {name: SHAFTSLAM__JOBS__KEEP_FINISHED_BYTES, value: "268435456"}
            # Pools sized 0 (the default) follow the cores the process sees, which is the CPU
            # limit below (std::thread::available_parallelism reads the cgroup quota).
          resources:
            requests: {cpu: "1", memory: 512Mi}
            # cache.max_bytes (256 MiB of JSON by default) plus the working set of running
            # studies; the memory limit must stay above both.
            limits: {cpu: "2", memory: 1Gi}
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities: {drop: [ALL]}
          # /healthz: the process is alive (restart it if not). /readyz: it takes requests
          # (503 from the moment shutdown begins, so the Service stops sending it any).
          livenessProbe:
            httpGet: {path: /healthz, port: http}
            periodSeconds: 10
            timeoutSeconds: 3
            failureThreshold: 3
          readinessProbe:
            httpGet: {path: /readyz, port: http}
            periodSeconds: 5
            timeoutSeconds: 3
            failureThreshold: 2
          startupProbe:
            httpGet: {path: /healthz, port: http}
            periodSeconds: 1
            failureThreshold: 30
          lifecycle:
            # A pause before SIGTERM while the endpoint is removed from the Service, so
            # no new connection arrives after the server has stopped accepting.
            preStop:
              exec: {command: ["sleep", "5"]}
          volumeMounts:
            # The root filesystem is read-only: the data directory (jobs.data_dir "data"
            # under WORKDIR /var/lib/shaftslam) is an emptyDir, writable by uid 10001 (a
            # volume is not filled from the image here, unlike Docker's named volumes). The
            # shared state is in Redis; what the process keeps here goes with the pod.
            - {name: data, mountPath: /var/lib/shaftslam/data}
      volumes:
        - name: data
          emptyDir: {sizeLimit: 1Gi}
---
apiVersion: v1
kind: Service
metadata:
  name: shaftslam
  labels: {app.kubernetes.io/name: shaftslam}
spec:
  selector: {app.kubernetes.io/name: shaftslam}
  ports:
    - {name: http, port: 8080, targetPort: http}
---
# Redis: one instance (the replicas' shared cache, jobs and work queue). A single instance on
# purpose: Redis replication or Sentinel is a separate decision (failover can lose the last
# writes). Its AOF is on a PersistentVolumeClaim, so jobs survive a restart of the pod; with
# an emptyDir instead (simpler, where losing them is acceptable), a restart of the Redis pod
# loses every job, queued or finished, and the cache.
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: redis-data
spec:
  accessModes: [ReadWriteOnce]
  resources:
    requests: {storage: 2Gi}
---
apiVersion: apps/v1
kind: Deployment
metadata:
  name: redis
  labels: {app.kubernetes.io/name: redis}
spec:
  replicas: 1
  # Recreate: never two Redis pods on one AOF (the volume is ReadWriteOnce anyway).
  strategy: {type: Recreate}
  selector:
    matchLabels: {app.kubernetes.io/name: redis}
  template:
    metadata:
      labels: {app.kubernetes.io/name: redis}
    spec:
      securityContext:
        runAsNonRoot: true
        runAsUser: 999
        runAsGroup: 999
        fsGroup: 999
        seccompProfile: {type: RuntimeDefault}
      containers:
        - name: redis
          image: redis:7
          # volatile-lru, NOT allkeys-lru: jobs and the work queue share this Redis with the
          # cache, and only cache entries have a TTL; see deploy/README.md.
          args:
            - --appendonly
            - "yes"
            - --appendfsync
            - everysec
            - --save
            - ""
            - --maxmemory
            - 1gb
            - --maxmemory-policy
            - volatile-lru
          ports:
            - {name: redis, containerPort: 6379}
          resources:
            requests: {cpu: 250m, memory: 1280Mi}
            # maxmemory plus headroom for the copy-on-write of an AOF rewrite.
            limits: {memory: 2Gi}
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities: {drop: [ALL]}
          livenessProbe:
            tcpSocket: {port: redis}
            periodSeconds: 10
          readinessProbe:
            exec: {command: ["redis-cli", "ping"]}
            periodSeconds: 5
          volumeMounts:
            - {name: data, mountPath: /data}
      volumes:
        - name: data
          persistentVolumeClaim: {claimName: redis-data}
---
apiVersion: v1
kind: Service
metadata:
  name: redis
  labels: {app.kubernetes.io/name: redis}
spec:
  selector: {app.kubernetes.io/name: redis}
  ports:
    - {name: redis, port: 6379, targetPort: redis}
