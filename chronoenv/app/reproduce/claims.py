"""The README's results table, regenerated from reproduce's own outputs.

Every scenario run records its claims (per dataset and protocol: the models ranked by their
sum of MSE, and the best model against the weekly histogram with its p-value) in
OUT/claims.json; OUT/README_table.md is the table made from that file alone, and
`splice_table` puts it into a README between the marker comments BEGIN and END.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from pathlib import Path

from chronoenv.app.reproduce.scenario_report import ScenarioResult, week_hist_comparison
from chronoenv.app.reproduce.tables import significance_word
from predictors.safe_files import atomic_write

CLAIMS_FILE = "claims.json"
TABLE_FILE = "README_table.md"
BEGIN = "<!-- chronoenv reproduce all: table begins -->"
END = "<!-- chronoenv reproduce all: table ends -->"
HELD_OUT = " (held-out)"
_RANKED = 4  # models listed per row


def claim(result: ScenarioResult) -> dict:
    """What one result says, as JSON: dataset, protocol, files, ranking, comparison."""
    ranking = sorted(((result.best_label(m), result.total(m)) for m in result.best), key=_sum)
    comparison = week_hist_comparison(result)
    held_out = result.name.endswith(HELD_OUT)
    return {
        "dataset": result.name.removesuffix(HELD_OUT),
        "protocol": "held-out" if held_out else "paper",
        "files": len({s.file for s in result.scores}),
        "ranking": [[label, total] for label, total in ranking],
        "week_hist": None
        if comparison is None
        else {
            "best": comparison.label,
            "best_sum": comparison.total,
            "week_hist": comparison.week,
            "week_hist_sum": comparison.week_total,
            "winner": comparison.winner,
            "p_value": comparison.p_value,
        },
        "failures": list(result.failures),
    }


def write_claims(out: Path, results: Mapping[str, Sequence[ScenarioResult]] | None) -> Path:
    """Merge the claims of `results` (scenario -> its results) into OUT/claims.json, then
    write OUT/README_table.md from that file; returns the table's path."""
    path = out / CLAIMS_FILE
    claims = json.loads(path.read_text(encoding="utf-8")) if path.is_file() else {}
    for scenario, scenario_results in (results or {}).items():
        claims[scenario] = [claim(r) for r in scenario_results]
    out.mkdir(parents=True, exist_ok=True)
    with atomic_write(path) as f:
        json.dump(claims, f, indent=1, sort_keys=True)
    table = out / TABLE_FILE
    with atomic_write(table) as f:
        f.write(results_table(claims) + "\n")
    return table


def results_table(claims: Mapping[str, list[dict]]) -> str:
    """The Markdown table of `claims` (the content of claims.json)."""
    lines = [
        "| scenario | dataset | protocol | files | best models (sum of MSE) "
        "| best model vs weekly histogram |",
        "|---|---|---|---|---|---|",
    ]
    for scenario in sorted(claims, key=_scenario_order):
        for row in claims[scenario]:
            ranked = ", ".join(f"{label} {total:.4g}" for label, total in row["ranking"][:_RANKED])
            lines.append(
                f"| {scenario} | {row['dataset']} | {row['protocol']} | {row['files']} "
                f"| {ranked} | {_comparison_cell(row['week_hist'])} |"
            )
    return "\n".join(lines)


def splice_table(readme: Path, table: str) -> Path:
    """Replace what lies between BEGIN and END in `readme` by `table` (atomically)."""
    text = readme.read_text(encoding="utf-8")
    start, end = text.find(BEGIN), text.find(END)
    if start < 0 or end < start:
        raise ValueError(f"{readme} has no table markers {BEGIN!r} ... {END!r}")
    body = f"{text[: start + len(BEGIN)]}\n{table.strip()}\n{text[end:]}"
    with atomic_write(readme) as f:
        f.write(body)
    return readme


def table_in(readme: Path) -> str:
    """The table between the markers of `readme`."""
    text = readme.read_text(encoding="utf-8")
    start, end = text.find(BEGIN), text.find(END)
    if start < 0 or end < start:
        raise ValueError(f"{readme} has no table markers {BEGIN!r} ... {END!r}")
    return text[start + len(BEGIN) : end].strip()


def _comparison_cell(comparison: dict | None) -> str:
    if comparison is None:
        return "no weekly histogram scored"
    p = comparison["p_value"]
    winner = comparison["winner"]
    loser = comparison["week_hist"] if winner == comparison["best"] else comparison["best"]
    return f"{winner} {significance_word(p)} better than {loser} (p = {p:.3g})"


def _sum(item: tuple[str, float]) -> float:
    return item[1]


def _scenario_order(scenario: str) -> int:
    order = ("door", "velocity", "pedestrians", "presence")
    return order.index(scenario) if scenario in order else len(order)
