"""The README's `compare --quick` table from a run's summary.csv.

    chronoenv compare --quick --out results/compare
    python experiments/quick_table.py results/compare/summary.csv

Per task: the static and oracle costs, and for each model its mean cost with its saving vs
static and the 95 % paired interval ("*": the interval lies above 0).
"""

from __future__ import annotations

import sys
from collections import defaultdict
from pathlib import Path

from chronoenv.app.compare.metrics import ORACLE_LABEL
from chronoenv.app.compare.summary import SummaryLine, read_csv
from chronoenv.core.models import STATIC
from chronoenv.utils.markdown import markdown_table

ENDS = (STATIC, ORACLE_LABEL)


def short(value: float | None) -> str:
    """Three significant digits, as the README shows them ("n/a": undefined)."""
    return "n/a" if value is None else f"{value:.3g}"


def quick_table(summary: Path) -> str:
    try:
        lines = read_csv(summary)
    except (OSError, ValueError) as err:
        raise SystemExit(f"{summary}: not a summary.csv of chronoenv compare ({err})") from err
    by_task: dict[str, dict[str, SummaryLine]] = defaultdict(dict)
    for line in lines:
        by_task[line.task][line.model] = line
    models = [m for m in dict.fromkeys(line.model for line in lines) if m not in ENDS]
    rows = []
    for task, cells in by_task.items():
        row = [task, *(short(cells[end].mean_cost) for end in ENDS)]
        for model in models:
            cell = cells[model]
            low, high = cell.saving_ci_low, cell.saving_ci_high
            star = "*" if low is not None and low > 0 else ""
            saving = f"{short(cell.saving)} [{short(low)}, {short(high)}]"
            row.append(f"{short(cell.mean_cost)} ({saving}){star}")
        rows.append(row)
    return markdown_table(["task", *ENDS, *models], rows)


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit("usage: python experiments/quick_table.py SUMMARY_CSV")
    print(quick_table(Path(sys.argv[1])))
