"""The paper's tables from episode records: Table II (towns x methods x tasks)
and Tables III / IV (success and time against pedestrian density), each as
Markdown, LaTeX and CSV in the paper's layouts.

Cell formats follow the paper: SR as ``k/n``, AT [s] with 2 decimals (Table
II) or 1 (Table IV), ALV and AAV with 2, PS with 3. A cell without records
shows ``-``.
"""

from __future__ import annotations

import csv
import io
import math

from drlth.eval.metrics import summarize

#: Town order of Table II; other towns follow alphabetically.
TOWN_ORDER = ("Town02", "Town01", "Town03", "Town07")
#: Density levels of Tables III and IV.
DENSITY_LEVELS = (0.0, 0.1, 0.2, 0.3, 0.4, 0.5)
MISSING = "-"
_CAP = (
    "Comparison of Different Methods in Terms of Average Navigation {} "
    "with Varying Pedestrian Densities"
)


def _num(x, nd: int) -> str:
    return MISSING if x is None or not math.isfinite(x) else f"{x:.{nd}f}"


def _sr(s: dict | None) -> str:
    return MISSING if s is None else f"{s['success']}/{s['episodes']}"


def _methods(rows: list[dict]) -> list[str]:
    seen: list[str] = []
    for r in rows:
        if r["method"] not in seen:
            seen.append(r["method"])
    return seen


def _group(rows: list[dict], key) -> dict:
    out: dict = {}
    for r in rows:
        out.setdefault(key(r), []).append(r)
    return {k: summarize(v, n_resamples=200) for k, v in out.items()}


class Table:
    """A table: a two-level header (groups over columns), a stub of 1-2 columns, a body."""

    def __init__(self, caption, label, stub, groups, columns, body, group_rows=False):
        self.caption = caption  #: caption text
        self.label = label  #: LaTeX label
        self.stub = stub  #: stub column names, e.g. ["Scenes", "Methods"]
        self.groups = groups  #: [(group name, number of columns)]
        self.columns = columns  #: sub-column names
        self.body = body  #: rows: stub values + cell strings
        self.group_rows = group_rows  #: first stub column spans its repeated values

    def flat_header(self) -> list[str]:
        """Column names with their group prefixed (CSV and Markdown)."""
        if len(self.groups) == 1:
            return list(self.stub) + list(self.columns)
        names = []
        i = 0
        for g, n in self.groups:
            for c in self.columns[i : i + n]:
                names.append(f"{g} {c}".strip())
            i += n
        return list(self.stub) + names

    def to_csv(self) -> str:
        """CSV text: flat header, one row per body row."""
        buf = io.StringIO()
        wr = csv.writer(buf, lineterminator="\n")
        wr.writerow(self.flat_header())
        wr.writerows(self.body)
        return buf.getvalue()

    def to_markdown(self) -> str:
        """GitHub Markdown table preceded by its caption."""
        head = self.flat_header()
        lines = [f"**{self.caption}**", ""]
        if len(self.groups) == 1:
            lines += [f"Columns: {self.groups[0][0]}.", ""]
        lines.append("| " + " | ".join(head) + " |")
        lines.append(
            "|"
            + "|".join([":---"] * len(self.stub) + ["---:"] * (len(head) - len(self.stub)))
            + "|"
        )
        prev = None
        for row in self.body:
            cells = list(row)
            if self.group_rows:
                if cells[0] == prev:
                    cells[0] = ""
                else:
                    prev = cells[0]
            lines.append("| " + " | ".join(cells) + " |")
        return "\n".join(lines) + "\n"

    def to_latex(self) -> str:
        """LaTeX ``table`` with booktabs rules and multirow/multicolumn like the paper."""
        ns = len(self.stub)
        spec_groups = "|".join("c" * n for _, n in self.groups)
        spec = "|".join(["c"] * ns) + "|" + spec_groups
        total = ns + len(self.columns)
        out = [
            "\\begin{table*}[h]",
            "    \\centering",
            f"    \\caption{{{self.caption}}}",
            f"    \\label{{{self.label}}}",
            f"    \\begin{{tabular}}{{{spec}}}",
            "        \\toprule",
        ]
        top = [f"\\multirow{{2}}{{*}}{{\\textbf{{{s}}}}}" for s in self.stub]
        for k, (g, n) in enumerate(self.groups):
            bar = "|" if k < len(self.groups) - 1 else ""
            top.append(f"\\multicolumn{{{n}}}{{c{bar}}}{{\\textbf{{{g}}}}}")
        out.append("        " + " & ".join(top) + " \\\\")
        if len(self.groups) == 1:
            out.append(f"        \\cmidrule(lr){{{ns + 1}-{total}}}")
        sub = [""] * ns + [f"\\textbf{{{c}}}" for c in self.columns]
        out.append("        " + " & ".join(sub) + " \\\\")
        out.append(f"        \\cmidrule(lr){{1-{total}}}")
        i = 0
        body = self.body
        while i < len(body):
            row = body[i]
            if self.group_rows:
                j = i
                while j < len(body) and body[j][0] == row[0]:
                    j += 1
                span = j - i
                for k in range(i, j):
                    first = f"\\multirow{{{span}}}{{*}}{{\\textbf{{{row[0]}}}}}" if k == i else ""
                    cells = [first, f"\\textbf{{{body[k][1]}}}"] + list(body[k][2:])
                    out.append("        " + " & ".join(_tex(c) for c in cells) + " \\\\")
                if j < len(body):
                    out.append(f"        \\cmidrule(lr){{1-{total}}}")
                i = j
            else:
                cells = [f"\\textbf{{{row[0]}}}"] + list(row[1:])
                out.append("        " + " & ".join(_tex(c) for c in cells) + " \\\\")
                i += 1
        out += ["        \\bottomrule", "    \\end{tabular}", "\\end{table*}"]
        return "\n".join(out) + "\n"


def _tex(s: str) -> str:
    return s.replace("_", "\\_").replace("%", "\\%")


def table2(rows: list[dict]) -> Table | None:
    """Table II from episode rows with a task (and no density); None when there are none."""
    rows = [r for r in rows if r.get("task") is not None and r.get("density") is None]
    if not rows:
        return None
    cells = _group(rows, lambda r: (r["town"], r["method"], r["task"]))
    towns = sorted(
        {r["town"] for r in rows},
        key=lambda t: (t not in TOWN_ORDER, TOWN_ORDER.index(t) if t in TOWN_ORDER else 0, t),
    )
    tasks = sorted({r["task"] for r in rows} | {1, 2})
    methods = _methods(rows)
    body = []
    for town in towns:
        for m in methods:
            if not any((town, m, k) in cells for k in tasks):
                continue
            line = [town, m]
            for k in tasks:
                s = cells.get((town, m, k))
                if s is None:
                    line += [MISSING] * 5
                else:
                    line += [
                        _sr(s),
                        _num(s["at_s"], 2),
                        _num(s["alv"], 2),
                        _num(s["aav"], 2),
                        _num(s["ps"], 3),
                    ]
            body.append(line)
    return Table(
        "Quantitative Comparisons of Different Methods in Simulated Environments Across Two Tasks",
        "result-sim",
        ["Scenes", "Methods"],
        [(f"Task {k}", 5) for k in tasks],
        ["SR", "AT", "ALV", "AAV", "PS"] * len(tasks),
        body,
        group_rows=True,
    )


def _density_table(rows: list[dict], which: str) -> Table | None:
    rows = [r for r in rows if r.get("density") is not None]
    if not rows:
        return None
    cells = _group(rows, lambda r: (r["method"], round(float(r["density"]), 1)))
    levels = sorted({round(float(r["density"]), 1) for r in rows} | set(DENSITY_LEVELS))
    body = []
    for m in _methods(rows):
        line = [m]
        for d in levels:
            s = cells.get((m, d))
            line.append(_sr(s) if which == "sr" else (MISSING if s is None else _num(s["at_s"], 1)))
        body.append(line)
    if which == "sr":
        cap = _CAP.format("Success Rate")
        label = "success_rate_table"
    else:
        cap = _CAP.format("Completion Time")
        label = "average_time_table"
    return Table(
        cap,
        label,
        ["Method"],
        [("Normalized Pedestrian Density", len(levels))],
        [f"{d:g}" for d in levels],
        body,
    )


def table3(rows: list[dict]) -> Table | None:
    """Table III (SR k/n against normalised density); None without density records."""
    return _density_table(rows, "sr")


def table4(rows: list[dict]) -> Table | None:
    """Table IV (AT [s] against normalised density); None without density records."""
    return _density_table(rows, "at")
