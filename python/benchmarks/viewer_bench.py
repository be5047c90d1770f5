"""What the live viewer costs: simulation steps per second of a scene (default `hair-in-current`)
bare, against the same scene running in the viewer with a headless browser attached and drawing.

    python python/benchmarks/viewer_bench.py [--scene hair-in-current] [--seconds 15] [--rounds 2]

Bare and viewer chunks of `--seconds` alternate (`--rounds` pairs) so that a change in the machine's
load hits both; the figures are the medians. Each round also prints the frames per second the tab
drew and the CPU cores chromium's processes used meanwhile (by process type). Prints figures, passes or fails nothing. Needs Debian's chromium
(python/fiberflow/viewer/setup_browser.sh) for the browser; `--no-browser` measures the viewer alone.
"""

from __future__ import annotations

import argparse
import os
import socket
import statistics
import sys
import time
from typing import Any

import fiberflow
from fiberflow.viewer.app import DEFAULT_RENDER_HZ, IDLE_FPS_CHOICES, Viewer
from fiberflow.viewer.browser import CHROMIUM_ARGS, chromium_path



def measure(
    scene: str, seconds: float, rounds: int, render_hz: float, browser: Any, idle_fps: str = "auto"
) -> list[tuple[float, float, float, float]]:
    """`rounds` pairs of (bare steps/s, viewer steps/s, browser frames/s, chromium CPU cores),
    alternating chunks of `seconds`.

    Bare: a simulation stepped one step at a time in this thread, the viewer paused and the browser
    tab on about:blank. Viewer: the viewer's own simulation playing, the tab showing it. Both
    simulations start from the scene's initial state and take turns, so they cover similar stretches
    of simulated time and see the same machine load.
    """
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    bare_sim = fiberflow.load(scene)
    bare_sim.step(1)  # warm-up (first-step allocations), as below for the viewer's simulation
    viewer = Viewer(
        fiberflow.load(scene), scene_name=scene, port=port, playing=False, render_hz=render_hz, idle_fps=idle_fps
    )
    viewer.start()
    viewer.worker.call(lambda sim: sim.step(1)).result(300)
    page = browser.new_page(viewport={"width": 1280, "height": 800}) if browser is not None else None
    if page is not None:
        page.set_default_timeout(300_000)
    out: list[tuple[float, float, float, float]] = []
    try:
        for _ in range(rounds):
            if page is not None:
                page.goto("about:blank")
            n0, t0 = bare_sim.step_count, time.perf_counter()
            while time.perf_counter() - t0 < seconds:
                bare_sim.step(1)
            bare = (bare_sim.step_count - n0) / (time.perf_counter() - t0)

            frames = 0.0
            if page is not None:
                page.goto(viewer.url)
                page.get_by_text("simulated time").first.wait_for()
            viewer.worker.play()
            time.sleep(1.0)  # let the first frames reach the tab
            n0 = viewer.worker.call(lambda sim: sim.step_count).result(300)
            started = _count_frames_start(page)
            cpu0 = _chromium_cpu() if page is not None else {}
            t0 = time.perf_counter()
            time.sleep(seconds)
            n1 = viewer.worker.call(lambda sim: sim.step_count).result(300)
            elapsed = time.perf_counter() - t0
            cpu1 = _chromium_cpu() if page is not None else {}
            frames = _count_frames_stop(page, started)
            browser_cores = {kind: (cpu1.get(kind, 0.0) - cpu0.get(kind, 0.0)) / elapsed for kind in cpu1}
            viewer.worker.pause()
            viewer.worker.call(lambda sim: None).result(300)
            out.append((bare, (n1 - n0) / elapsed, frames, sum(browser_cores.values())))
            busy = ", ".join(f"{kind} {c:.2f}" for kind, c in sorted(browser_cores.items()) if c >= 0.01)
            print(
                f"round {len(out)}: bare {bare:.2f} steps/s, viewer {out[-1][1]:.2f} steps/s"
                + (f" (tab drawing {frames:.1f} frames/s; chromium cores: {busy})" if page is not None else ""),
                flush=True,
            )
    finally:
        if page is not None:
            page.close()
        viewer.stop()
    return out


def _chromium_cpu() -> dict[str, float]:
    """CPU seconds used so far by chromium's processes, by process type (`gpu-process` is where
    software WebGL draws, `renderer` runs the page's JavaScript). Linux /proc; empty elsewhere."""
    out: dict[str, float] = {}
    tick = os.sysconf("SC_CLK_TCK") if hasattr(os, "sysconf") else 100
    try:
        pids = [p for p in os.listdir("/proc") if p.isdigit()]
    except OSError:
        return out
    for pid in pids:
        try:
            with open(f"/proc/{pid}/cmdline", "rb") as f:
                # chromium rewrites its children's titles: arguments may be space-separated
                cmd = f.read().replace(b"\0", b" ").split()
            if not cmd or b"chrom" not in os.path.basename(cmd[0]):
                continue
            with open(f"/proc/{pid}/stat") as f:
                fields = f.read().rsplit(")", 1)[1].split()
        except OSError:
            continue
        kind = next((a[7:].decode() for a in cmd if a.startswith(b"--type=")), "browser")
        out[kind] = out.get(kind, 0.0) + (int(fields[11]) + int(fields[12])) / tick
    return out


def _count_frames_start(page: Any) -> bool:
    """Count the tab's animation frames (what it manages to draw) from now on."""
    if page is None:
        return False
    page.evaluate(
        "() => { window.__ffFrames = 0; window.__ffT0 = performance.now();"
        " const f = () => { window.__ffFrames++; requestAnimationFrame(f); }; requestAnimationFrame(f); }"
    )
    return True


def _count_frames_stop(page: Any, started: bool) -> float:
    if page is None or not started:
        return 0.0
    frames, span_ms = page.evaluate("() => [window.__ffFrames, performance.now() - window.__ffT0]")
    return float(frames) / max(span_ms / 1000.0, 1e-9)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scene", default="hair-in-current")
    ap.add_argument("--seconds", type=float, default=10.0, help="length of each measured chunk")
    ap.add_argument("--rounds", type=int, default=4, help="bare/viewer pairs, alternating")
    ap.add_argument("--render-hz", type=float, default=DEFAULT_RENDER_HZ)
    ap.add_argument(
        "--idle-fps",
        default="auto",
        choices=IDLE_FPS_CHOICES,
        help="the viewer's idle frame rate (default auto, the viewer's default; unlimited: no cap)",
    )
    ap.add_argument("--no-browser", action="store_true", help="measure the viewer with no tab attached")
    args = ap.parse_args()

    chromium = chromium_path()
    use_browser = not args.no_browser
    if use_browser and not os.path.exists(chromium):
        print(
            f"viewer_bench: chromium not found at {chromium}; run setup_browser.sh or pass --no-browser",
            file=sys.stderr,
        )
        return 2
    pw = browser = None
    if use_browser:
        from playwright.sync_api import sync_playwright

        pw = sync_playwright().start()
        browser = pw.chromium.launch(executable_path=chromium, args=CHROMIUM_ARGS, headless=True)
    try:
        results = measure(args.scene, args.seconds, args.rounds, args.render_hz, browser, args.idle_fps)
    finally:
        if browser is not None:
            browser.close()
        if pw is not None:
            pw.stop()
    bare = [r[0] for r in results]
    viewed = [r[1] for r in results]
    b, v = statistics.median(bare), statistics.median(viewed)
    where = "with a headless chromium tab attached (software WebGL)" if use_browser else "with no tab attached"
    tab = ""
    if use_browser:
        tab = (
            f"; the tab drew {statistics.median(r[2] for r in results):.1f} frames/s with chromium on "
            f"{statistics.median(r[3] for r in results):.2f} cores"
        )
    print(
        f"{args.scene}: bare {b:.2f} steps/s; viewer {where} {v:.2f} steps/s; "
        f"viewer cost {100.0 * (1.0 - v / b):.1f}% (render {args.render_hz:g} Hz, idle frame rate {args.idle_fps}, "
        f"{os.cpu_count()} CPUs){tab}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
