"""``drlth compare A B``: paired SR of two evaluation runs on the same seeds (McNemar)."""

from __future__ import annotations

import json


def register(sub) -> None:
    """Add the ``compare`` sub-command."""
    p = sub.add_parser(
        "compare", help="paired SR of two eval runs on the same seeds, exact McNemar test"
    )
    p.add_argument("run_a", help="eval folder (or its episodes.csv)")
    p.add_argument("run_b", help="eval folder (or its episodes.csv)")
    p.add_argument("--json", action="store_true", help="one JSON record per cell")
    p.set_defaults(func=run)


def run(args) -> int:
    """Handler of ``drlth compare``."""
    from drlth.eval.compare import compare_runs

    recs = compare_runs(args.run_a, args.run_b)
    if args.json:
        for r in recs:
            print(json.dumps(r))
        return 0
    print("| cell | pairs | SR A | SR B | A only | B only | McNemar p |")
    print("|---|---:|---:|---:|---:|---:|---:|")
    for r in recs:
        cell = " ".join(
            f"{k}={r[k]}" for k in ("town", "task", "density", "weather") if r[k] not in (None, "")
        )
        print(
            f"| {cell} | {r['pairs']} | {r['sr_a']:.2f} | {r['sr_b']:.2f} | {r['a_only']} | "
            f"{r['b_only']} | {r['p_mcnemar']:.3g} |"
        )
    return 0
