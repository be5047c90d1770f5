"""How the viewer's tests and benchmark start Debian's chromium headless (software WebGL).

Playwright's own browser download is never used: `setup_browser.sh` installs Debian's chromium and
Playwright launches it through `executable_path`.
"""

from __future__ import annotations

import os
import shutil

#: Flags for a headless chromium on a machine without GPU or network: software WebGL through
#: SwiftShader, and no background connections (this machine refuses them).
CHROMIUM_ARGS = [
    "--no-sandbox",
    "--disable-gpu",
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
    "--disable-dev-shm-usage",
]


def chromium_path() -> str:
    """The chromium executable: `$FIBERFLOW_CHROMIUM`, else `chromium` on PATH, else Debian's path."""
    return os.environ.get("FIBERFLOW_CHROMIUM") or shutil.which("chromium") or "/usr/bin/chromium"
