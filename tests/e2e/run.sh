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
  # playwright-core downloads no browser; the lock file pins it. (Skipped when node_modules was
  # installed from this package.json and lock file by this node: the stamp says which.)
  local stamp
  stamp=$(cd "$here" && { node --version; cat package.json package-lock.json; } | sha256sum)
  if [ "$(cat "$here/node_modules/.installed-stamp" 2>/dev/null)" != "$stamp" ]; then
    (cd "$here" && npm ci --no-audit --no-fund && echo "$stamp" > node_modules/.installed-stamp)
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
