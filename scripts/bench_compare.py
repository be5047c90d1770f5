#!/usr/bin/env python3
"""Compare the `fluid` and `lagrangian` benchmarks of an old revision against HEAD.

Each revision is checked out in its own git worktree under /tmp and built in its own target
directory (`cargo bench --no-run`, the `bench` profile unless `--profile` says otherwise). The
benchmark binaries then run alternately, old and new, for N rounds (the order flips every round,
so a machine that gets busier or quieter drifts both alike). Every line of their output of the
form `<label> median <x> ms` is a figure; the script prints, per benchmark section and label, the
median over the rounds for each revision and the ratio new/old, marking ratios above 1.05.

Run from the repository root:

    scripts/bench_compare.py                      # ea3ab95 against HEAD, 3 rounds, 64³
    scripts/bench_compare.py --old main --rounds 5 --fluid-args 32 64 --lagrangian-args 64

Figures from a busy machine are noisy: compare only old and new of one run.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import statistics
import subprocess
import sys
from pathlib import Path

BENCHES = ("fluid", "lagrangian")
FIGURE = re.compile(r"^(?P<label>.*?)\s*median\s+(?P<value>[0-9.]+)\s*ms")


def sh(*cmd: str, cwd: Path | None = None, env: dict[str, str] | None = None) -> str:
    """Run `cmd`, returning its stdout; stderr passes through."""
    return subprocess.run(cmd, cwd=cwd, env=env, check=True, stdout=subprocess.PIPE, text=True).stdout


def checkout(repo: Path, rev: str, tag: str) -> Path:
    """A detached worktree of `rev` at /tmp/fiberflow-bench-<tag>-<sha>."""
    sha = sh("git", "rev-parse", "--short=10", f"{rev}^{{commit}}", cwd=repo).strip()
    path = Path("/tmp") / f"fiberflow-bench-{tag}-{sha}"
    if not path.exists():
        sh("git", "worktree", "add", "--detach", str(path), sha, cwd=repo)
    return path


def build(tree: Path, target: Path, profile: str) -> dict[str, Path]:
    """Build the benchmarks of `tree` into `target`; returns bench name -> executable."""
    env = dict(os.environ, CARGO_TARGET_DIR=str(target))
    cmd = ["cargo", "bench", "--no-run", "--message-format=json", "-p", "fiberflow-core", "--profile", profile]
    for b in BENCHES:
        cmd += ["--bench", b]
    exes: dict[str, Path] = {}
    for line in sh(*cmd, cwd=tree, env=env).splitlines():
        msg = json.loads(line)
        if msg.get("reason") == "compiler-artifact" and msg.get("executable"):
            name = msg["target"]["name"]
            if name in BENCHES and "bench" in msg["target"]["kind"]:
                exes[name] = Path(msg["executable"])
    missing = set(BENCHES) - set(exes)
    if missing:
        sys.exit(f"{tree}: no executable for {sorted(missing)}")
    return exes


def figures(output: str) -> dict[tuple[str, str], float]:
    """(section, label) -> ms for every `<label> median <x> ms` line; a section is the last
    `== … ==` header. A header that carries a figure (`== <section>: <label> median <x> ms ==`)
    is its section and a figure at once."""
    out: dict[tuple[str, str], float] = {}
    section = ""
    for raw in output.splitlines():
        line = raw.strip()
        if line.startswith("=="):
            section = line.strip("= ")
            head, sep, rest = section.partition(":")
            m = FIGURE.match(rest.strip()) if sep else None
            if m:
                section = head
                out[(section, m["label"])] = float(m["value"])
            continue
        m = FIGURE.match(line)
        if m:
            out[(section, m["label"])] = float(m["value"])
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--old", default="ea3ab95", help="old revision (default: ea3ab95)")
    ap.add_argument("--new", default="HEAD", help="new revision (default: HEAD)")
    ap.add_argument("--rounds", type=int, default=3, help="alternating rounds (default: 3)")
    ap.add_argument("--profile", default="bench", help="cargo profile (default: bench, i.e. dist)")
    ap.add_argument("--fluid-args", nargs="*", default=["64"], help="grid sizes of --bench fluid (default: 64)")
    ap.add_argument("--lagrangian-args", nargs="*", default=["64"], help="grid size of --bench lagrangian")
    ap.add_argument("--threshold", type=float, default=1.05, help="mark ratios above this (default: 1.05)")
    a = ap.parse_args()

    repo = Path(sh("git", "rev-parse", "--show-toplevel").strip())
    args = {"fluid": a.fluid_args, "lagrangian": a.lagrangian_args}
    exes = {}
    for tag, rev in (("old", a.old), ("new", a.new)):
        tree = checkout(repo, rev, tag)
        print(f"building {tag} ({rev}) in {tree}", file=sys.stderr, flush=True)
        exes[tag] = build(tree, Path("/tmp") / f"fiberflow-bench-target-{tag}", a.profile)

    runs: dict[str, dict[tuple[str, str, str], list[float]]] = {"old": {}, "new": {}}
    for r in range(a.rounds):
        order = ("old", "new") if r % 2 == 0 else ("new", "old")
        for bench in BENCHES:
            for tag in order:
                print(f"round {r + 1}/{a.rounds}: {bench} {tag}", file=sys.stderr, flush=True)
                out = sh(str(exes[tag][bench]), *args[bench])
                for (section, label), v in figures(out).items():
                    runs[tag].setdefault((bench, section, label), []).append(v)

    keys = [k for k in runs["new"] if k in runs["old"]]
    print(f"# {a.old} (old) against {a.new} (new): median ms over {a.rounds} alternating rounds, "
          f"profile {a.profile}, fluid {' '.join(a.fluid_args)}, lagrangian {' '.join(a.lagrangian_args)}")
    print("| bench | section | figure | old ms | new ms | new/old |")
    print("|---|---|---|---|---|---|")
    for bench, section, label in keys:
        old = statistics.median(runs["old"][(bench, section, label)])
        new = statistics.median(runs["new"][(bench, section, label)])
        ratio = new / old if old > 0 else float("nan")
        mark = " **slower**" if ratio > a.threshold else ""
        print(f"| {bench} | {section} | {label} | {old:.3f} | {new:.3f} | {ratio:.3f}{mark} |")
    only = {t: sorted(k for k in runs[t] if k not in runs["old" if t == "new" else "new"]) for t in runs}
    for tag, ks in only.items():
        for k in ks:
            print(f"(only in {tag}: {' / '.join(k)})")


if __name__ == "__main__":
    main()
