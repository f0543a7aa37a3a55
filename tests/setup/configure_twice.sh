#!/usr/bin/env bash
# A second configure of a build folder must leave every generated compile and link line as the
# first wrote it; otherwise `make test` followed by `make run` rebuilds the whole project.
# Configures the source tree twice with the release preset into a scratch folder and compares
# every flags.make, link.txt and includes file of every target.
set -euo pipefail
src="$1"
dir="$(mktemp -d)"
trap 'rm -rf "$dir"' EXIT
snapshot() {
  (cd "$dir" && find . \( -name flags.make -o -name link.txt -o -name includes_CXX.rsp \) \
    -print0 | sort -z | xargs -0 md5sum)
}
cmake --preset release -S "$src" -B "$dir" -Wno-dev >/dev/null
first="$(snapshot)"
n="$(printf '%s\n' "$first" | grep -c flags.make || true)"
if [ "$n" -lt 10 ]; then
  echo "configure_twice: only $n flags.make files generated; the configure did not run as expected"
  exit 1
fi
cmake --preset release -S "$src" -B "$dir" -Wno-dev >/dev/null
second="$(snapshot)"
if [ "$first" != "$second" ]; then
  echo "configure_twice: the second configure changed these generated files:"
  diff <(printf '%s\n' "$first") <(printf '%s\n' "$second") || true
  exit 1
fi
echo "configure_twice: $n targets' flags unchanged by a second configure"
