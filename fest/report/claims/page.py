"""The claims page: the table of verdicts as markdown, its header, and the measured section of
the methods the thesis makes no claim about.
"""

from __future__ import annotations

import zlib
from collections.abc import Sequence

import numpy as np
import pandas as pd

from fest.experiments.reproduction import (
    THRESHOLD_FACTORS,
    THRESHOLD_READING,
    Plan,
)
from fest.experiments.stats import N_BOOT, episode_matrix, mean_ci
from fest.learning.methods import METHOD_LABELS
from fest.report.claims.catalogue import CLAIM_SEED
from fest.report.claims.rules.base import (
    NEAR_OPTIMAL,
    VERDICT_MEANINGS,
    VERDICTS,
    shortest_steps,
)
from fest.report.claims.rules.optimal import first_near_optimal

__all__ = ["claims_header", "claims_markdown", "measured_markdown", "measured_table"]


def _cell(text: str) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def _summary_lines(table: pd.DataFrame, readings: Sequence[str]) -> list[str]:
    lines = ["## Summary", "", "| verdict | meaning | "
             + " | ".join(f"claims ({r})" for r in readings) + " |",
             "| --- | --- | " + " | ".join("---" for _ in readings) + " |"]
    for verdict in VERDICTS:
        counts = [int((table[table["reading"] == r]["verdict"] == verdict).sum())
                  for r in readings]
        lines.append(f"| **{verdict}** | {VERDICT_MEANINGS[verdict]} | "
                     + " | ".join(str(c) for c in counts) + " |")
    return [*lines, ""]


def _link(figure: str, figures: str | None) -> str:
    return f" ([figure]({figures}/{figure}))" if figure and figures is not None else ""


def claims_markdown(table: pd.DataFrame, header: str, figures: str | None = None) -> str:
    """The claims page: a summary of verdicts, the claims table (measured and verdict per
    reading), why each claim that does not hold fully does not, and the rules that changed
    with the verdict under the previous rule.

    Parameters
    ----------
    table : pandas.DataFrame
        :func:`evaluate_claims`.
    header : str
        Markdown put first (:func:`claims_header`).
    figures : str, optional
        The figures folder relative to the page; with it, each "why" links its figure.
    """
    readings = list(dict.fromkeys(table["reading"]))
    columns = ["claim", "figures", "thesis", "rule"]
    for reading in readings:
        columns += [f"measured ({reading})", f"verdict ({reading})"]
    lines = [header, "", *_summary_lines(table, readings), "## The claims", "",
             "| " + " | ".join(columns) + " |",
             "| " + " | ".join("---" for _ in columns) + " |"]
    for claim, rows in table.groupby("claim", sort=False):
        first = rows.iloc[0]
        cells = [f"`{claim}`", first["figures"], f"“{first['thesis']}”", first["rule"]]
        for reading in readings:
            row = rows[rows["reading"] == reading]
            cells += ([row.iloc[0]["measured"], f"**{row.iloc[0]['verdict']}**"]
                      if len(row) else ["", "not measured"])
        lines.append("| " + " | ".join(_cell(c) for c in cells) + " |")
    whys = table[table["why"].fillna("") != ""] if "why" in table.columns else table[:0]
    if len(whys):
        lines += ["", "## Why a claim does not hold (fully)", "",
                  "For every claim and reading whose verdict is not “holds”: the reason, with "
                  "numbers computed from the runs or the model.", ""]
        for row in whys.itertuples(index=False):
            lines.append(f"- `{row.claim}` ({row.reading}, **{row.verdict}**): {row.why}"
                         + _link(row.figure, figures))
    changed = (table[table["previous_rule"].fillna("") != ""]
               if "previous_rule" in table.columns else table[:0])
    if len(changed):
        lines += ["", "## Rules that changed", "",
                  "Each claim whose rule was changed is also decided under its previous rule, "
                  "on the same runs, so that a changed verdict can be traced to the rule. The "
                  "changes: episode 1 (the tree of one history) is left out of every window; "
                  "methods are compared by the per-run difference of paired runs; one per-run "
                  "definition of approaching the optimum; pruning measured at the first peak; "
                  "time against size only where size varies; stability as the largest change "
                  "from one episode to the next.", "",
                  "| claim | reading | previous rule | measured (previous rule) | verdict "
                  "(previous rule) | verdict (rule above) |",
                  "| --- | --- | --- | --- | --- | --- |"]
        for row in changed.itertuples(index=False):
            lines.append("| " + " | ".join(_cell(c) for c in (
                f"`{row.claim}`", row.reading, row.previous_rule, row.previous_measured,
                f"**{row.previous_verdict}**", f"**{row.verdict}**")) + " |")
    return "\n".join(lines) + "\n"


def measured_table(results: pd.DataFrame, methods: Sequence[str], last: int = 10,
                   domains: Sequence[str] | None = None) -> pd.DataFrame:
    """What is measured where the thesis states no claim (SPITI and TeXDYNA next to the rest).

    Per (reading, domain, method): the runs, the first episode within :data:`NEAR_OPTIMAL` x
    the shortest path per run as median [IQR] over the runs that reach it (and how many
    never do), and the mean steps of the last ``last`` episodes with their 95% bootstrap CI
    over runs (seeded from :data:`CLAIM_SEED`).

    Returns
    -------
    pandas.DataFrame
        Columns ``reading, domain, method, runs, first_near_optimal, never, last_steps,
        last_ci``.
    """
    rows = []
    names = sorted(results["reading"].unique()) if len(results) else []
    domains = sorted(results["domain"].unique()) if domains is None else list(domains)
    for reading in names:
        for domain in domains:
            for method in methods:
                values = episode_matrix(results, reading, domain, method, "steps")
                if values is None:
                    continue
                first = first_near_optimal(values, shortest_steps(domain))
                hit = first[~np.isnan(first)]
                quartiles = np.percentile(hit, [25, 50, 75]) if len(hit) else None
                tail = values[:, -last:].mean(axis=1)
                rng = np.random.default_rng([CLAIM_SEED, zlib.crc32(domain.encode()),
                                             zlib.crc32(method.encode())])
                ci = mean_ci(tail, rng)
                rows.append({
                    "reading": reading, "domain": domain, "method": method,
                    "runs": values.shape[0],
                    "first_near_optimal": "never" if quartiles is None else
                    f"{quartiles[1]:g} [{quartiles[0]:g}, {quartiles[2]:g}]",
                    "never": int(np.isnan(first).sum()),
                    "last_steps": float(tail.mean()),
                    "last_ci": f"[{ci.low:.1f}, {ci.high:.1f}]"})
    return pd.DataFrame(rows, columns=["reading", "domain", "method", "runs",
                                       "first_near_optimal", "never", "last_steps", "last_ci"])


def measured_markdown(table: pd.DataFrame, last: int = 10) -> str:
    """:func:`measured_table` as a markdown section ("" when it is empty)."""
    if not len(table):
        return ""
    structure = set(table["method"]) & {"spiti", "texdyna"}
    about = ("SPITI and TeXDYNA (Sec. 2.4.2, 2.4.2.2, Alg. 7) are background in the thesis; "
             "no claim of Chapter 4 is about them, so they are measured here next to the "
             "others." if structure else
             "The methods side by side on one measure (SPITI and TeXDYNA were not run for these "
             "results).")
    lines = ["", "## Measured: no claim in the thesis", "",
             about + " Per run, the first episode from episode 2 on with steps at most "
             f"{NEAR_OPTIMAL} x the shortest path, median [IQR] over the runs that reach it; "
             f"mean steps of the last {last} episodes, 95% bootstrap CI over runs.", "",
             "| reading | domain | method | runs | first near-optimal episode | runs never | "
             f"mean steps, last {last} | CI |",
             "| --- | --- | --- | --- | --- | --- | --- | --- |"]
    for row in table.itertuples(index=False):
        label = METHOD_LABELS.get(row.method, row.method)
        lines.append(f"| {row.reading} | {row.domain} | {label} | {row.runs} | "
                     f"{row.first_near_optimal} | {row.never} | {row.last_steps:.1f} | "
                     f"{row.last_ci} |")
    return "\n".join(lines) + "\n"


def claims_header(plan: Plan, size: str, readings: Sequence[str],
                  seconds: float | None = None) -> str:
    """The header of a claims page: what was run, with which settings, and how it was decided.

    ``seconds``: the wall time of the experiments, when known (``meta.json``).
    """
    took = f" The experiments took {seconds / 60:.0f} min of wall time." if seconds else ""
    lines = [f"# Claims of Chapter 4: {size} reproduction", "",
             "Generated by `fest reproduce`"
             + (" from the full results (do not edit)." if size == "full" else
                " (not the full size: `docs/claims.md` comes from full results only)."),
             "",
             f"- {plan.runs} runs x {plan.episodes} episodes per (reading, domain, method), "
             f"seed {plan.seed}, {plan.pairing} runs"
             + (" (run i of every method on a domain shares its environment and agent "
                "streams; methods are compared by per-run differences)"
                if plan.pairing == "paired" else "") + "; rules and intervals: "
             f"`fest.report.claims.CLAIMS`, 95% percentile bootstrap over runs ({N_BOOT} "
             f"resamples).{took}",
             "- Episode 1 runs with an empty tree; the thesis omits it from its plots "
             "(docs/ambiguities.md#first-episode), and every window here leaves it out.",
             "- Memory is measured three times: in the thesis' units (`tree_size`, "
             "docs/internals.md#size-units), in real bytes of this implementation "
             "(`tree_bytes`, the deep size of the live structure after each episode) and in "
             "the bytes of its packed copy (`tree_packed_bytes`, the flat arrays of "
             "`structure.pack()` after each episode, docs/internals.md#packed); each memory "
             "claim has a `-bytes` and a `-packed` twin, each with its own verdict.",
             "- Timing claims are wall-clock times of this machine.",
             f"- \"Approaches optimal\", everywhere: per run, the first episode >= 2 with steps "
             f"at most {NEAR_OPTIMAL} x the shortest path; a method's episode is the median "
             "over runs (docs/ambiguities.md#approach-optimal)."]
    for reading in readings:
        s = plan.settings(reading)
        cap = " (capped for this size)" if reading in plan.max_steps else ""
        lines.append(f"- reading `{reading}`: lambda {s.lambda_}, decay every "
                     f"{s.decay_every}, max_steps {s.max_steps:,}{cap}.")
    lines.append(f"- The pruning-threshold runs (psi and xi thresholds x"
                 f"{', x'.join(f'{f:g}' for f in THRESHOLD_FACTORS)}) use the "
                 f"{THRESHOLD_READING} reading on taxi and room.")
    lines.append("- Figs. 4.18-4.20 (active milliseconds) carry no claim in the thesis.")
    return "\n".join(lines)
