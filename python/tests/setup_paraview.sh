#!/usr/bin/env bash
# Installs the client the VTK output tests open runs with: Debian's ParaView (pvpython) and
# xvfb-run for its offscreen rendering. Without them (no root, no sudo, no Debian) the tests that
# need pvpython are skipped and the VTK checks run with VTK's own readers.
set -euo pipefail
if command -v pvpython >/dev/null 2>&1 && command -v xvfb-run >/dev/null 2>&1; then
    exit 0
fi
SUDO=""
if [ "$(id -u)" -ne 0 ]; then
    if ! command -v sudo >/dev/null 2>&1; then
        echo "setup_paraview: not root and no sudo: the pvpython tests will be skipped" >&2
        exit 0
    fi
    SUDO="sudo"
fi
if ! command -v apt-get >/dev/null 2>&1; then
    echo "setup_paraview: no apt-get: the pvpython tests will be skipped" >&2
    exit 0
fi
$SUDO apt-get update
DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y --no-install-recommends paraview python3-paraview xvfb xauth
