#!/usr/bin/env bash
# The explorer's end-to-end tests: installs what they need (playwright-core from the lock file;
# Debian's chromium if /usr/bin/chromium is missing) and runs them against the given binary
# (default target/debug/larvamech, which `cargo test` builds).
#
#   tests/e2e/run.sh [path/to/larvamech]
#   tests/e2e/run.sh --setup-only          (chromium and playwright-core only; .ci/run starts it
#                                           early, beside the build)
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
root="$(cd "$here/../.." && pwd)"
setup() {
  if [ ! -x /usr/bin/chromium ]; then
    apt-get update
    DEBIAN_FRONTEND=noninteractive apt-get install -y chromium
  fi
  # playwright-core downloads no browser; the lock file pins it. (Skipped when the lock file's
  # install is already there.)
  if ! cmp -s "$here/package-lock.json" "$here/node_modules/.package-lock.json.installed"; then
    (cd "$here" && npm ci --no-audit --no-fund && cp package-lock.json node_modules/.package-lock.json.installed)
  fi
}
if [ "${1:-}" = --setup-only ]; then
  setup
  exit 0
fi
binary="${1:-$root/target/debug/larvamech}"
if [ ! -x "$binary" ]; then
  (cd "$root" && cargo build --locked -p larvamech-cli)
fi
setup
cd "$here"
LARVAMECH="$binary" node --test --test-concurrency=1 explorer.test.mjs
