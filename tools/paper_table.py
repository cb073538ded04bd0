"""Print a finished run's comparison with both papers as Markdown (the README's first table).

    .venv/bin/python tools/paper_table.py results/delft [results/real-delft …]

Reads ``blom2021/comparison.csv`` and ``he2022/experiment1/comparison.csv`` of each results
directory (written by the ``compare_blom`` and ``summarize_he_experiment1`` rules) and prints
one table: the paper's value, then this run's value with each 95 % interval the file carries
(every pair of ``<name>_low`` / ``<name>_high`` columns), one column per results directory.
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


def _cell(row: pd.Series) -> str:
    s = _fmt(row["this_run"])
    for low in [c for c in row.index if c.endswith("_low")]:
        high = low[: -len("_low")] + "_high"
        if high in row.index and not pd.isna(row[low]):
            s += f" [{_fmt(row[low])}, {_fmt(row[high])}]"
    return s


def table(dirs: list[Path]) -> str:
    """The Markdown table of the comparison files under each of ``dirs``."""
    frames = {d: {study: pd.read_csv(d / rel) for study, rel in FILES.items()} for d in dirs}
    lines = ["| study | quantity | paper | " + " | ".join(f"this run: `{d.name}`" for d in dirs) + " |",
             "|---|---|---|" + "---|" * len(dirs)]
    for study in FILES:
        base = frames[dirs[0]][study]
        for _, row in base.iterrows():
            cells = []
            for d in dirs:
                df = frames[d][study]
                match = df[df["quantity"] == row["quantity"]]
                cells.append(_cell(match.iloc[0]) if len(match) else "")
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
