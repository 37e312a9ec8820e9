#!/usr/bin/env bash
# Formats the repository's sources: C++ with clang-format (.clang-format), the page (JavaScript,
# HTML, CSS) and the Node tooling (JavaScript) with Prettier (.prettierrc.json), and lints the
# JavaScript with ESLint (eslint.config.js).
#   scripts/format.sh          rewrites the files in place (ESLint only reports)
#   scripts/format.sh --check  changes nothing; lists the files that differ and fails if any do
set -euo pipefail
cd "$(dirname "$0")/.."
mapfile -t files < <(git ls-files '*.cpp' '*.h')
mapfile -t js < <(git ls-files '*.js' '*.mjs')
mapfile -t page < <(git ls-files '*.html' '*.css')
if [ "${1:-}" = --check ]; then
  unformatted=()
  for f in "${files[@]}"; do
    clang-format --style=file --dry-run --Werror "$f" >/dev/null 2>&1 || unformatted+=("$f")
  done
  if [ ${#unformatted[@]} -gt 0 ]; then
    printf 'not formatted (run scripts/format.sh): %s\n' "${unformatted[@]}" >&2
    exit 1
  fi
  echo "format: ${#files[@]} C++ files follow .clang-format"
  if ! npx --no-install prettier --check --log-level warn "${js[@]}" "${page[@]}"; then
    echo "not formatted (run scripts/format.sh): the JavaScript, HTML or CSS files above" >&2
    exit 1
  fi
  echo "format: ${#js[@]} JavaScript and ${#page[@]} HTML/CSS files follow .prettierrc.json"
  npx --no-install eslint --max-warnings 0 "${js[@]}"
  echo "lint: ${#js[@]} JavaScript files pass eslint.config.js"
else
  clang-format --style=file -i "${files[@]}"
  npx --no-install prettier --write --log-level warn "${js[@]}" "${page[@]}"
  npx --no-install eslint "${js[@]}" || true
fi
