"""The README's `compare --quick` table from a run's summary.csv.

    chronoenv compare --quick --out results/compare
    python experiments/quick_table.py results/compare/summary.csv

Per task: the static and oracle costs, and for each model its mean cost with its saving vs
static and the 95 % paired interval ("*": the interval lies above 0).
"""

from __future__ import annotations

import csv
import sys
from collections import defaultdict
from pathlib import Path

from chronoenv.markdown import markdown_table

ENDS = ("static", "oracle")


def short(value: str) -> str:
    """Three significant digits, as the README shows them."""
    return f"{float(value):.3g}"


def quick_table(summary: Path) -> str:
    with summary.open(newline="") as f:
        rows = list(csv.DictReader(f))
    by_task: dict[str, dict[str, dict[str, str]]] = defaultdict(dict)
    for row in rows:
        by_task[row["task"]][row["model"]] = row
    models = [m for m in dict.fromkeys(row["model"] for row in rows) if m not in ENDS]
    lines = []
    for task, cells in by_task.items():
        line = [task, short(cells["static"]["mean_cost"]), short(cells["oracle"]["mean_cost"])]
        for model in models:
            row = cells[model]
            low, high = row["saving_ci_low"], row["saving_ci_high"]
            star = "*" if float(low) > 0 else ""
            saving = f"{short(row['saving'])} [{short(low)}, {short(high)}]"
            line.append(f"{short(row['mean_cost'])} ({saving}){star}")
        lines.append(line)
    return markdown_table(["task", *ENDS, *models], lines)


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit("usage: python experiments/quick_table.py SUMMARY_CSV")
    print(quick_table(Path(sys.argv[1])))
