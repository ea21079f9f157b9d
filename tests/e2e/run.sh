#!/usr/bin/env bash
# The explorer's end-to-end tests: installs what they need (playwright-core from the lock file;
# Debian's chromium if /usr/bin/chromium is missing) and runs them against the given binary
# (default target/debug/larvamech, which `cargo test` builds).
#
#   tests/e2e/run.sh [path/to/larvamech]
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
root="$(cd "$here/../.." && pwd)"
binary="${1:-$root/target/debug/larvamech}"
if [ ! -x "$binary" ]; then
  (cd "$root" && cargo build --locked -p larvamech-cli)
fi
if [ ! -x /usr/bin/chromium ]; then
  apt-get update
  DEBIAN_FRONTEND=noninteractive apt-get install -y chromium
fi
cd "$here"
# playwright-core downloads no browser; the lock file pins it.
npm ci --no-audit --no-fund
LARVAMECH="$binary" node --test --test-concurrency=1 explorer.test.mjs
