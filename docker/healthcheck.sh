#!/bin/bash
# The image's HEALTHCHECK: GET /api/health on the container's own port (bash's /dev/tcp, so the
# image needs no HTTP client). Healthy when the server answers 200, or 401 when it wants a token
# this script was not given (LAPMESH_TOKEN / LAPMESH_TOKEN_FILE are used when set).
set -eu
token=${LAPMESH_TOKEN:-}
if [ -z "$token" ] && [ -n "${LAPMESH_TOKEN_FILE:-}" ] && [ -r "$LAPMESH_TOKEN_FILE" ]; then
  token=$(tr -d '[:space:]' <"$LAPMESH_TOKEN_FILE")
fi
auth=""
[ -z "$token" ] || auth="Authorization: Bearer $token"$'\r\n'
exec 3<>"/dev/tcp/127.0.0.1/${LAPMESH_PORT:-8080}"
printf 'GET /api/health HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n%s\r\n' "$auth" >&3
read -r -t 4 protocol status _ <&3
[ "$status" = 200 ] || [ "$status" = 401 ]
