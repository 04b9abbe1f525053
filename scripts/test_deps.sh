#!/usr/bin/env bash
# System packages the tests use: Debian's Chromium (browser tests, driven by Playwright) and
# PostgreSQL (the server's Postgres tests). Installed only when missing; tests that need them skip
# with a visible reason where they cannot be installed (no apt-get, not root).
set -uo pipefail
need=()
[ -x /usr/bin/chromium ] || need+=(chromium)
ls /usr/lib/postgresql/*/bin/initdb >/dev/null 2>&1 || need+=(postgresql)
if [ ${#need[@]} -eq 0 ]; then
    exit 0
fi
if ! command -v apt-get >/dev/null; then
    echo "test_deps: apt-get not found; missing ${need[*]} (those tests will skip)" >&2
    exit 0
fi
SUDO=""
if [ "$(id -u)" -ne 0 ]; then
    if command -v sudo >/dev/null && sudo -n true 2>/dev/null; then SUDO="sudo -n"; else
        echo "test_deps: not root; missing ${need[*]} (those tests will skip)" >&2
        exit 0
    fi
fi
echo "test_deps: installing ${need[*]}"
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq >/dev/null || echo "test_deps: apt-get update failed" >&2
# postgresql's package starts a cluster as a service where it can; the tests start their own server
$SUDO apt-get install -y -qq --no-install-recommends "${need[@]}" >/dev/null \
    || echo "test_deps: could not install ${need[*]} (those tests will skip)" >&2
exit 0
