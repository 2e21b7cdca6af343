"""``table.md`` of ``packexplore figures``: the figures' numbers as text, and every planner's cells."""

from __future__ import annotations

import statistics
from typing import Any

from packexplore.figures import group_by, iterations_to, map_label


def _mean_count(values: list[int]) -> str:
    """A mean count, with a decimal when small (0.2 must not read as 0)."""
    mean = statistics.fmean(values)
    return f"{mean:.0f}" if mean == 0 or mean >= 10 else f"{mean:.1f}"


def _spread(rows: list[dict[str, Any]], column: str, form: str) -> str:
    """``mean ± std`` of ``column`` over the rows that have it, ``(k/n)`` if some lack it; ``-`` if none do."""
    values = [float(row[column]) for row in rows if row.get(column) is not None]
    if not values:
        return "-"
    text = f"{statistics.fmean(values):{form}} ± {statistics.pstdev(values):{form}}"
    return text if len(values) == len(rows) else f"{text} ({len(values)}/{len(rows)})"


def markdown_table(rows: list[dict[str, Any]], errors: int) -> str:
    """``table.md``: the figures' numbers, every planner's cells, and the failed-run count."""
    lines = ["# Results", "", "Mean ± std over seeds; `≥` marks levels some runs never reached "
             "(they count with their last iteration). One iteration = one planning round.", ""]  # fmt: skip
    for planner, level, title in (("pack", "0.9", "Fig. 5: pack, iterations to 90 %"),
                                  ("population", "0.8", "Fig. 8: population, iterations to 80 %"),
                                  ("pack", "0.8", "Fig. 9: pack, iterations to 80 %")):  # fmt: skip
        chosen = [r for r in rows if r["planner"] == planner]
        if not chosen:
            continue
        rcs = sorted({r["rc"] for r in chosen})
        lines += [f"## {title}", "", "| map | N | " + " | ".join(f"R_c {rc:g}" for rc in rcs) + " |",
                  "|---|---|" + "---|" * len(rcs)]  # fmt: skip
        for (scenario, robots), group in group_by(chosen, "scenario", "robots").items():
            cells = [iterations_to([r for r in group if r["rc"] == rc], level) for rc in rcs]
            texts = " | ".join(c.text() if c else "-" for c in cells)
            lines.append(f"| {map_label(scenario)} | {robots} | {texts} |")
        lines.append("")
    lines += ["## All planners", "",
              "| planner | map | N | R_c | runs | coverage at end | it to 80 % | it to 90 % | disconnected steps "
              "| runs disconnected | stalls | T_90 s | overlap ratio | wall s |",
              "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]  # fmt: skip
    for (planner, scenario, robots, rc), group in group_by(rows, "planner", "scenario", "robots", "rc").items():
        coverage = [r["coverage_final"] for r in group]
        violations = [r["connectivity_violations"] for r in group]
        stalls = [r["stalls"] for r in group if r["stalls"] is not None]
        eighty, ninety = iterations_to(group, "0.8"), iterations_to(group, "0.9")
        stall_text = f"{statistics.fmean(stalls):.0f}" if stalls else "-"
        lines.append(
            f"| {planner} | {map_label(scenario)} | {robots} | {rc:g} | {len(group)} "
            f"| {statistics.fmean(coverage):.3f} ± {statistics.pstdev(coverage):.3f} "
            f"| {eighty.text() if eighty else '-'} | {ninety.text() if ninety else '-'} "
            f"| {_mean_count(violations)} | {sum(v > 0 for v in violations)}/{len(group)} "
            f"| {stall_text} | {_spread(group, 't90_s', '.0f')} | {_spread(group, 'overlap_ratio', '.2f')} "
            f"| {statistics.fmean(r['wall_s'] for r in group):.0f} |"
        )
    lines += ["", f"{len(rows)} runs ok, {errors} failed (rows with status `error` are left out). "
              "T_90 and the overlap ratio (sim/metrics.py) are `-` in rows written before they existed; "
              "`(k/n)` after one counts the runs that have it (T_90: that reached 90 %)."]
    return "\n".join(lines) + "\n"
