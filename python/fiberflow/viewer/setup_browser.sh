#!/usr/bin/env bash
# Installs the browser the viewer tests drive: Debian's chromium (headless, software WebGL through
# SwiftShader). Playwright's own browser download (`playwright install`) is never used.
set -euo pipefail
if command -v chromium >/dev/null 2>&1; then
    echo "chromium already installed: $(command -v chromium)"
    exit 0
fi
SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
$SUDO apt-get update
DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y --no-install-recommends chromium fonts-liberation
