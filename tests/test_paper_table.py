"""tools/paper_table.py: the README's comparison table from comparison.csv files."""

from __future__ import annotations

import pandas as pd

from conftest import load_tool


def _tool():
    return load_tool("paper_table")


def _write(root, blom_cgr):
    (root / "blom2021").mkdir(parents=True)
    (root / "he2022" / "experiment1").mkdir(parents=True)
    pd.DataFrame({"quantity": ["annual_cgr", "ir_max"], "paper": [0.063, 0.023], "this_run": [blom_cgr, 0.0197],
                  "ci95_low": [blom_cgr - 1e-5, 0.0196], "ci95_high": [blom_cgr + 1e-5, 0.0198],
                  "ci95_whole_mc_low": [blom_cgr - 6e-5, None], "ci95_whole_mc_high": [blom_cgr + 6e-5, None],
                  "scenario": "x"}).to_csv(root / "blom2021" / "comparison.csv", index=False)
    pd.DataFrame({"quantity": ["annual_cgr @ 0:1"], "paper": [3.0e-3], "this_run": [2.822e-3],
                  "ci95_low": [2.815e-3], "ci95_high": [2.828e-3], "scenario": "x"}).to_csv(
        root / "he2022" / "experiment1" / "comparison.csv", index=False)


def test_table_rows_carry_paper_value_and_both_intervals(tmp_path):
    tool = _tool()
    _write(tmp_path / "delft", 0.06678)
    _write(tmp_path / "real-delft", 0.05135)
    lines = tool.table([tmp_path / "delft", tmp_path / "real-delft"]).splitlines()
    assert lines[0].startswith("| study | quantity | paper | `delft` |") and lines[0].endswith("`real-delft` |")
    assert len(lines) == 2 + 3
    assert lines[2] == "| Blom 2021 | annual_cgr | 0.063 | 0.06678 | 0.06677 – 0.06679 | 0.06672 – 0.06684 | 0.05135 |"
    assert lines[3] == "| Blom 2021 | ir_max | 0.023 | 0.0197 | 0.0196 – 0.0198 |  | 0.0197 |"
    assert lines[4] == "| He 2022 Exp. I | annual_cgr @ 0:1 | 0.003 | 0.002822 | 0.002815 – 0.002828 |  | 0.002822 |"


def test_a_missing_comparison_file_is_named(tmp_path, capsys):
    tool = _tool()
    assert tool.main([str(tmp_path)]) == 1
    assert f"{tmp_path / 'blom2021/comparison.csv'}: not found" in capsys.readouterr().err
