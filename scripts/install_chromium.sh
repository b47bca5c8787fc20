#!/usr/bin/env bash
# Install headless Chromium (Debian's `chromium` package) for the report's browser test, when absent.
# It says so before installing; it needs root and apt-get (CI containers run as root), and otherwise
# says what to run and leaves the browser test to skip. PIO_INSPECT_NO_BROWSER=1 skips it entirely.
set -euo pipefail
if [ "${PIO_INSPECT_NO_BROWSER:-}" = "1" ]; then
    exit 0
fi
if command -v chromium >/dev/null 2>&1 || command -v chromium-browser >/dev/null 2>&1; then
    exit 0
fi
if [ "$(id -u)" -ne 0 ]; then
    echo "install_chromium.sh: chromium is absent and this is not root: not installing it; the browser test will be skipped (install it with 'sudo apt-get install chromium', or set PIO_INSPECT_NO_BROWSER=1)" >&2
    exit 0
fi
if ! command -v apt-get >/dev/null 2>&1; then
    echo "install_chromium.sh: chromium is absent and there is no apt-get: not installing it; the browser test will be skipped (install Chromium yourself, or set PIO_INSPECT_NO_BROWSER=1)" >&2
    exit 0
fi
echo "install_chromium.sh: chromium is absent: installing Debian's chromium and fonts-dejavu-core with apt-get (set PIO_INSPECT_NO_BROWSER=1 to skip this and the browser test)" >&2
export DEBIAN_FRONTEND=noninteractive
apt-get update -qq >&2
apt-get install -y -qq --no-install-recommends chromium fonts-dejavu-core >&2
