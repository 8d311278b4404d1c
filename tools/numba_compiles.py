"""Which Numba functions compile (or load from the cache) while a command runs, and how long
each takes.

Wraps ``Dispatcher.compile`` so that every compilation of a signature, nested ones
included (a kernel compiles its callees while it is typed), is timed: inclusive seconds
and self seconds (without the nested compilations), in CPU time of the process (on a
shared machine the wall time mostly measures the other work) and in wall time, and
whether it came from the cache.
Run a ``drlth`` command under it::

    NUMBA_CACHE_DIR=$(mktemp -d) python tools/numba_compiles.py -- \
        eval --checkpoint checkpoints/drlth-town02 --town Town02 --task 1 --episodes 1 --workers 1

The table goes to stderr when the command ends (``--out FILE``: also as JSON).
"""

from __future__ import annotations

import argparse
import json
import sys
import time


def install() -> list[dict]:
    """Start recording; returns the list that the records are appended to."""
    from numba.core import dispatcher

    records: list[dict] = []
    stack: list[list[float]] = []  # nested [cpu, wall] of the compilations in progress
    orig = dispatcher.Dispatcher.compile

    def compile(self, sig):
        key = (self.py_func.__module__, self.py_func.__qualname__)
        n_before = len(self.overloads)
        hits_before = sum(self._cache_hits.values())
        stack.append([0.0, 0.0])
        c0 = time.process_time()
        t0 = time.perf_counter()
        try:
            return orig(self, sig)
        finally:
            dc = time.process_time() - c0
            dt = time.perf_counter() - t0
            nested_c, nested = stack.pop()
            if stack:
                stack[-1][0] += dc
                stack[-1][1] += dt
            new = len(self.overloads) > n_before
            if new:
                hit = sum(self._cache_hits.values()) > hits_before
                records.append(
                    {
                        "module": key[0],
                        "function": key[1],
                        "signature": str(sig),
                        "inclusive_s": dc,
                        "self_s": dc - nested_c,
                        "inclusive_wall_s": dt,
                        "self_wall_s": dt - nested,
                        "cached": hit,
                        "parallel": bool(self.targetoptions.get("parallel")),
                        "depth": len(stack),
                    }
                )

    dispatcher.Dispatcher.compile = compile
    return records


def report(records: list[dict], top: int = 60) -> str:
    """A table of the records, slowest self time first, and totals."""
    lines = []
    total_self = sum(r["self_s"] for r in records)
    top_level = sum(r["inclusive_s"] for r in records if r["depth"] == 0)
    n_cached = sum(r["cached"] for r in records)
    top_wall = sum(r["inclusive_wall_s"] for r in records if r["depth"] == 0)
    lines.append(
        f"{len(records)} signatures ({n_cached} from the cache), {top_level:.1f} s CPU in "
        f"top-level compiles ({total_self:.1f} s self time summed; {top_wall:.1f} s wall)"
    )
    per_fn: dict[str, list[dict]] = {}
    for r in records:
        per_fn.setdefault(f"{r['module']}.{r['function']}", []).append(r)
    multi = {k: v for k, v in per_fn.items() if len(v) > 1}
    for r in sorted(records, key=lambda r: -r["self_s"])[:top]:
        par = (" parallel" if r["parallel"] else "") + (" (cache)" if r["cached"] else "")
        lines.append(
            f"{r['self_s']:7.2f} s self {r['inclusive_s']:7.2f} s incl CPU  d{r['depth']}{par}  "
            f"{r['module']}.{r['function']}"
        )
    if multi:
        lines.append("functions compiled for more than one signature:")
        for k, v in sorted(multi.items()):
            lines.append(f"  {k}: {len(v)}")
            for r in v:
                lines.append(f"      {r['signature'][:200]}")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--out", help="also write the records as JSON here")
    p.add_argument("--top", type=int, default=60)
    p.add_argument("command", nargs=argparse.REMAINDER, help="-- then drlth's arguments")
    args = p.parse_args(argv)
    cmd = [a for a in args.command if a != "--"] if args.command[:1] == ["--"] else args.command
    records = install()
    from drlth.cli.main import main as drlth_main

    t0 = time.perf_counter()
    c0 = time.process_time()
    try:
        rc = drlth_main(cmd)
    finally:
        wall = time.perf_counter() - t0
        cpu = time.process_time() - c0
        print(report(records, args.top), file=sys.stderr)
        print(f"command: {cpu:.1f} s CPU, {wall:.1f} s wall", file=sys.stderr)
        if args.out:
            with open(args.out, "w") as f:
                json.dump({"wall_s": wall, "cpu_s": cpu, "records": records}, f, indent=1)
    return int(rc or 0)


if __name__ == "__main__":
    raise SystemExit(main())
