# lapmesh HTTP service on Debian 12, in two stages: `build` installs the toolchain with
# scripts/setup.sh (the one list of packages) and builds Release without tests or
# benchmarks; the runtime image holds the binary, the web page with its npm packages and only the
# shared libraries the binary loads. From the repository root (see docs/deploy.md):
#   docker/make-base-image.sh         # debian:bookworm: pulled, or made with debootstrap
#   DOCKER_BUILDKIT=1 docker build -f docker/Dockerfile -t lapmesh .
#       [--secret id=ca_certs,src=/etc/ssl/certs/ca-certificates.crt]   # TLS-intercepting proxy
#   docker run -d -p 127.0.0.1:8080:8080 -v lapmesh-data:/data -e LAPMESH_TOKEN=... lapmesh
# Configuration: LAPMESH_* variables (or `lapmesh serve` options after the image name).
ARG BASE=debian:bookworm

FROM ${BASE} AS build
RUN apt-get update -qq \
    && apt-get install -y -qq --no-install-recommends ca-certificates ccache \
    && rm -rf /var/lib/apt/lists/*
WORKDIR /opt/lapmesh
ENV LAPMESH_TESTS=0
# Each step copies only what it needs, so a source edit reuses the package and npm layers.
COPY scripts/setup.sh scripts/
RUN scripts/setup.sh packages && rm -rf /var/lib/apt/lists/*
COPY package.json package-lock.json ./
# An extra CA bundle, for networks whose proxy intercepts TLS: a build secret, never in a layer.
RUN --mount=type=secret,id=ca_certs \
    if [ -s /run/secrets/ca_certs ]; then export NODE_EXTRA_CA_CERTS=/run/secrets/ca_certs; fi \
    && scripts/setup.sh npm && mkdir -p node_modules
COPY . .
RUN --mount=type=cache,target=/root/.cache/ccache \
    LAPMESH_CMAKE_ARGS="-DCMAKE_CXX_COMPILER_LAUNCHER=ccache" scripts/setup.sh build \
    && strip build/cli/lapmesh \
    && build/cli/lapmesh --help >/dev/null
# The Debian packages of every shared library the binary loads: the runtime stage installs these.
RUN for lib in $(ldd build/cli/lapmesh | awk '$2 == "=>" {print $3}'); do \
      real=$(readlink -f "$lib"); found=; \
      for path in "$lib" "$real" "/usr$lib" "${real#/usr}"; do \
        found=$(dpkg -S "$path" 2>/dev/null | head -n1 | cut -d: -f1) && [ -n "$found" ] && break; \
      done; \
      [ -n "$found" ] || { echo "no package ships $lib" >&2; exit 1; }; \
      echo "$found"; \
    done | sort -u > runtime-packages.txt \
    && cat runtime-packages.txt

FROM ${BASE}
# No manual pages, documentation or translations from the packages (as in Debian's -slim images).
RUN printf '%s\n' 'path-exclude /usr/share/doc/*' 'path-include /usr/share/doc/*/copyright' \
      'path-exclude /usr/share/man/*' 'path-exclude /usr/share/info/*' \
      'path-exclude /usr/share/locale/*' 'path-exclude /usr/share/lintian/*' \
      > /etc/dpkg/dpkg.cfg.d/lapmesh-slim
COPY --from=build /opt/lapmesh/runtime-packages.txt /tmp/
RUN apt-get update -qq \
    && apt-get install -y -qq --no-install-recommends $(cat /tmp/runtime-packages.txt) \
    && rm -rf /var/lib/apt/lists/* /tmp/runtime-packages.txt \
    && useradd --system --uid 10001 --user-group --home-dir /data --shell /usr/sbin/nologin lapmesh \
    && mkdir -p /data && chown lapmesh:lapmesh /data
COPY --from=build /opt/lapmesh/build/cli/lapmesh /usr/local/bin/lapmesh
COPY --from=build /opt/lapmesh/web /opt/lapmesh/web
COPY --from=build /opt/lapmesh/node_modules /opt/lapmesh/node_modules
# The sample meshes of the page's Sample menu (--samples-dir's default).
COPY --from=build /opt/lapmesh/data /opt/lapmesh/data
COPY docker/healthcheck.sh /usr/local/bin/lapmesh-healthcheck
COPY scripts/batch_item.sh /usr/local/bin/lapmesh-batch-item

# Inside the container the server listens on every interface, for -p to reach it. The page, its
# npm packages and the samples are under /opt/lapmesh, not around the binary (whose defaults are
# the folders of the checkout it was built in).
ENV LAPMESH_HOST=0.0.0.0 LAPMESH_PORT=8080 LAPMESH_DATA_DIR=/data \
    LAPMESH_WEB_DIR=/opt/lapmesh/web LAPMESH_SAMPLES_DIR=/opt/lapmesh/data \
    LAPMESH_VENDOR_DIR=/opt/lapmesh/node_modules
USER lapmesh
WORKDIR /data
VOLUME /data
EXPOSE 8080
HEALTHCHECK --interval=5s --timeout=5s --start-period=60s --retries=3 CMD ["/usr/local/bin/lapmesh-healthcheck"]
# SIGTERM: stop accepting, cancel jobs, finish requests, exit 0 within LAPMESH_SHUTDOWN_SECONDS
# (default 8 s, under `docker stop`'s 10 s).
STOPSIGNAL SIGTERM
ENTRYPOINT ["/usr/local/bin/lapmesh", "serve"]
