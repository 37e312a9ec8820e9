# lapmesh HTTP service on Debian 12. Build from the repository root:
#   docker build -f docker/Dockerfile -t lapmesh .
#   docker run -p 8080:8080 -v lapmesh-data:/data lapmesh [--token T] [--cache-mb N] ...
# Arguments after the image name are extra `lapmesh serve` options.
FROM debian:bookworm

RUN apt-get update -qq && apt-get install -y -qq --no-install-recommends ca-certificates \
    && rm -rf /var/lib/apt/lists/*
WORKDIR /opt/lapmesh
COPY . .
RUN scripts/setup.sh && rm -rf /var/lib/apt/lists/* \
    && useradd --system --home-dir /data lapmesh && mkdir -p /data && chown lapmesh /data

USER lapmesh
VOLUME /data
EXPOSE 8080
# Inside the container the server must listen on every interface for -p to reach it.
ENTRYPOINT ["/opt/lapmesh/build/server/lapmesh", "serve", "--host", "0.0.0.0", "--port", "8080", \
            "--data-dir", "/data", "--web-dir", "/opt/lapmesh/web"]
