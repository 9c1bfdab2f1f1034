# Three shaftslam replicas sharing one Redis, behind nginx on port 8080.
#   docker compose -f deploy/compose.yaml up --build
#   curl -s localhost:8080/healthz
# Not runnable on the development machines or in CI (no container engine there); see
# deploy/README.md for what is tested instead.
name: shaftslam

x-shaftslam: &shaftslam
  build:
    context: ..
    dockerfile: Dockerfile
  image: shaftslam:0.8.2
  environment:
    SHAFTSLAM__REDIS__URL: redis://redis:6379/0
    SHAFTSLAM__LOG__FORMAT: json
    # Finished jobs' results, well below Redis' maxmemory (1gb), leaving room for the cache.
    SHAFTSLAM__JOBS__KEEP_FINISHED_BYTES: "268435456"
  # The image's data directory (jobs.data_dir, /var/lib/shaftslam/data) is a VOLUME: each
  # replica gets an anonymous volume there, filled from the image and so owned by uid 10001.
  depends_on:
    redis:
      condition: service_healthy
  healthcheck:
    test: ["CMD", "curl", "-fsS", "http://127.0.0.1:8080/healthz"]
    interval: 10s
    timeout: 3s
    start_period: 5s
    retries: 3
  # Above server.shutdown_grace_s (30 s), so that in-flight requests finish on `down`.
  stop_grace_period: 40s
  restart: unless-stopped

services:
  shaftslam-1: *shaftslam
  shaftslam-2: *shaftslam
  shaftslam-3: *shaftslam

  redis:
    image: redis:7
    # --appendonly yes: jobs and the work queue survive a restart of Redis (the volume below
    # keeps the AOF).
    # --maxmemory-policy volatile-lru, NOT allkeys-lru: the job records, results and the work
    # queue live in this Redis beside the result cache. Only the cache entries have a TTL
    # (redis.cache_ttl_s), and volatile-lru evicts only keys with a TTL, so a full Redis drops
    # cached results and never a job or a queued item. Should Redis fill up with jobs alone, it
    # refuses further writes (OOM) instead of losing any; the replicas then refuse new jobs.
    # Keep jobs.keep_finished_bytes well below maxmemory, and leave the container memory
    # headroom above maxmemory for the copy-on-write of an AOF rewrite.
    command:
      - redis-server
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
    volumes:
      - redis-data:/data
    healthcheck:
      test: ["CMD", "redis-cli", "ping"]
      interval: 5s
      timeout: 3s
      retries: 10
    restart: unless-stopped

  nginx:
    image: nginx:1.27
    ports:
      - "8080:8080"
    volumes:
      - ./nginx.conf:/etc/nginx/nginx.conf:ro
      - ./nginx-proxy.conf:/etc/nginx/shaftslam-proxy.conf:ro
    # Started (not healthy): nginx resolves the replicas' names at start, which needs them
    # to exist; it then leaves out any that fails until it answers again.
    depends_on:
      - shaftslam-1
      - shaftslam-2
      - shaftslam-3
    restart: unless-stopped

volumes:
  redis-data:
