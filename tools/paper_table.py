"""Print a finished run's comparison with both papers as Markdown (the README's first table).

    .venv/bin/python tools/paper_table.py results/delft [results/real-delft …]

Reads ``blom2021/comparison.csv`` and ``he2022/experiment1/comparison.csv`` of each results
directory (written by the ``compare_blom`` and ``summarize_he_experiment1`` rules) and prints
one table: the paper's value, the first directory's value with its 95 % intervals (the crash
runs given the demand, ``ci95_low``/``_high``; the whole Monte Carlo, ``ci95_whole_mc_*``),
and the value of each further directory.
Nothing is typed by hand: rerun it after a run and paste its output.
"""

from __future__ import annotations

import sys
from pathlib import Path

import pandas as pd

FILES = {"Blom 2021": "blom2021/comparison.csv", "He 2022 Exp. I": "he2022/experiment1/comparison.csv"}


def _fmt(v: float) -> str:
    if pd.isna(v):
        return ""
    a = abs(v)
    if a >= 1e4:
        return f"{v:,.0f}"
    return f"{v:.3g}" if 0 < a < 1e-3 else f"{v:.4g}"


def _interval(row: pd.Series, prefix: str) -> str:
    low, high = row.get(f"{prefix}_low"), row.get(f"{prefix}_high")
    if low is None or pd.isna(low):
        return ""
    return f"{_fmt(low)} – {_fmt(high)}"


def table(dirs: list[Path]) -> str:
    """The Markdown table of the comparison files under each of ``dirs``: the first with its
    intervals (crash runs given the demand; whole Monte Carlo), the others' estimates beside it."""
    frames = {d: {study: pd.read_csv(d / rel) for study, rel in FILES.items()} for d in dirs}
    others = "".join(f" `{d.name}` |" for d in dirs[1:])
    lines = [f"| study | quantity | paper | `{dirs[0].name}` | 95 % (runs, given demand) | 95 % (whole MC) |{others}",
             "|---|---|---|---|---|---|" + "---|" * (len(dirs) - 1)]
    for study in FILES:
        for _, row in frames[dirs[0]][study].iterrows():
            cells = [_fmt(row["this_run"]), _interval(row, "ci95"), _interval(row, "ci95_whole_mc")]
            for d in dirs[1:]:
                df = frames[d][study]
                match = df[df["quantity"] == row["quantity"]]
                cells.append(_fmt(match["this_run"].iloc[0]) if len(match) else "")
            lines.append(f"| {study} | {row['quantity']} | {_fmt(row['paper'])} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main(argv: list[str]) -> int:
    if not argv:
        print(__doc__, file=sys.stderr)
        return 2
    dirs = [Path(a) for a in argv]
    for d in dirs:
        for rel in FILES.values():
            if not (d / rel).is_file():
                print(f"{d / rel}: not found; run the workflow first", file=sys.stderr)
                return 1
    print(table(dirs))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
