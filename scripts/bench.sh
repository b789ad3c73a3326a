#!/usr/bin/env bash
# Every benchmark, one after another (they measure; they do not pass or fail). Not part of CI.
# Run one: `npm run bench -- sim-step` (the name of a file in bench/ without its extension).
set -uo pipefail
cd "$(dirname "$0")/.."
mkdir -p bench/results
only="${1:-}"
status=0
for f in bench/*.ts bench/*.py bench/*.sh; do
  [ -e "$f" ] || continue
  name=$(basename "${f%.*}")
  [ -n "$only" ] && [ "$only" != "$name" ] && continue
  echo "=== bench: $name"
  case "$f" in
    *.ts) node --import tsx "$f" || status=1 ;;
    *.py) .venv/bin/python "$f" || status=1 ;;
    *.sh) bash "$f" || status=1 ;;
  esac
done
exit $status
