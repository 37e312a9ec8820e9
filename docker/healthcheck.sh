#!/bin/bash
# The image's HEALTHCHECK: GET /api/health on the container's own port (bash's /dev/tcp, so the
# image needs no HTTP client). The probe needs no token, even when the server wants one for the
# rest of /api; healthy when it answers 200.
set -eu
exec 3<>"/dev/tcp/127.0.0.1/${LAPMESH_PORT:-8080}"
printf 'GET /api/health HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n\r\n' >&3
read -r -t 4 protocol status _ <&3
[ "$status" = 200 ]
