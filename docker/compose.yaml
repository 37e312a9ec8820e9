# lapmesh with Docker Compose. From the repository root:
#   docker/make-base-image.sh && DOCKER_BUILDKIT=1 docker build -f docker/Dockerfile -t lapmesh .
#   openssl rand -hex 24 > docker/lapmesh.token      # the API token, a secret: the container's
#   chown 10001 docker/lapmesh.token; chmod 600 docker/lapmesh.token   # user (uid 10001) reads it
#   docker compose -f docker/compose.yaml up -d                     # one server, 127.0.0.1:8080
#   docker compose -f docker/compose.yaml --profile replicas up -d  # + 2 replicas behind nginx, 127.0.0.1:8081
# (docker-compose, Debian's Compose v1, takes the same arguments.) All servers share the volume
# lapmesh-data; the replicas profile can also run alone: `... --profile replicas up -d proxy`.

x-lapmesh: &lapmesh
  image: ${LAPMESH_IMAGE:-lapmesh:latest}
  restart: unless-stopped
  volumes:
    - lapmesh-data:/data
  secrets:
    - lapmesh_token
  environment:
    LAPMESH_TOKEN_FILE: /run/secrets/lapmesh_token
    LAPMESH_CACHE_MB: ${LAPMESH_CACHE_MB:-1024}
    LAPMESH_WORKERS: ${LAPMESH_WORKERS:-1}
  # The cache budget plus the working memory of a job and of the requests in flight (an
  # eigensolve at k = 500 on 500k vertices needs a few GB on its own).
  mem_limit: ${LAPMESH_MEMORY:-4g}
  # Above LAPMESH_SHUTDOWN_SECONDS (8): a stop finishes requests in flight before the kill.
  stop_grace_period: 15s

services:
  lapmesh:
    <<: *lapmesh
    ports:
      - "127.0.0.1:${LAPMESH_PUBLISH_PORT:-8080}:8080"

  replica-1:
    <<: *lapmesh
    profiles: [replicas]
  replica-2:
    <<: *lapmesh
    profiles: [replicas]
  proxy:
    image: ${LAPMESH_PROXY_IMAGE:-lapmesh-proxy:latest}
    build:
      context: ..
      dockerfile: docker/nginx.Dockerfile
    profiles: [replicas]
    restart: unless-stopped
    depends_on: [replica-1, replica-2]
    ports:
      - "127.0.0.1:${LAPMESH_PROXY_PORT:-8081}:8080"

volumes:
  lapmesh-data:

secrets:
  lapmesh_token:
    file: ${LAPMESH_TOKEN_SECRET:-./lapmesh.token}
