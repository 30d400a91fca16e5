"""The paper's material: its claims tested on our runs, its Table 3 beside ours, its beta figure.

Jin, "Optimized Fuzzy PID Temperature Control Strategy Based on Improved Particle Swarm
Optimization" (CAIC 2026). The general leaderboard is in ``report.py``, which calls this.
"""

from __future__ import annotations

import pandas as pd

from .plan import ELITE_FRACTIONS, PAPER_ELITE_FRACTION, SENSITIVITY_BETAS, beta_label, elite_label
from .tables import fmt, markdown_table, median_run, ok_runs, pairing_sentence, rank_sentence, values_cell

__all__ = ["PAPER_TABLE", "SCHEMES", "claims", "claims_section", "beta_section", "elite_section", "table3_section"]

#: The paper's Table 3 (its own Simulink set-up): overshoot %, settling time s, ITAE.
PAPER_TABLE = {
    "A": ("conventional PID", 27.00, 600.0, 2.57e6),
    "B": ("empirical fuzzy", 6.00, 204.0, 2.84e5),
    "C": ("standard PSO", 0.00, 194.5, 2.78e5),
    "D": ("IPSO", 0.48, 183.5, 2.47e5),
    "E": ("LMPSO", 1.63, 105.5, 2.43e5),
}
#: Our stand-ins for the paper's schemes.
SCHEMES = {"A": "ziegler_nichols", "B": "empirical_fuzzy", "C": "pso", "D": "ipso", "E": "lmpso"}


def claims(runs: pd.DataFrame, nominal: pd.DataFrame, tested: pd.DataFrame | None = None,
           known: dict | None = None) -> list[str]:
    """Sentences saying which of the paper's claims hold here, with the numbers (``claims.py``'s rule).

    ``tested`` is ``claims.evaluate_claims(runs, known=known)`` if already computed (the
    comparisons made then in ``known``, for the constriction PSO's family to reuse).
    """
    from .claims import claims_lines, constriction_line, evaluate_claims

    med = nominal.set_index("controller")
    out = []
    if {"pso", "ipso", "lmpso"} <= set(med.index):
        c = {k: med.loc[k, "cost_median"] for k in ("pso", "ipso", "lmpso")}
        order = " < ".join(sorted(c, key=c.get))
        out.append(f"Median nominal cost: PSO {fmt(c['pso'])}, IPSO {fmt(c['ipso'])}, LMPSO {fmt(c['lmpso'])} "
                   f"(order {order}; the paper's Table 3: LMPSO < IPSO < PSO in ITAE).")
    pairing = pairing_sentence(runs)
    out += [pairing] if pairing else []
    if tested is None:
        known = {}  # the comparisons made, for the constriction PSO's family to reuse
        tested = evaluate_claims(runs, known=known)
    out += claims_lines(tested)
    out += constriction_line(runs, tested, known)
    if "lmpso" in med.index:
        best = nominal.iloc[0]
        out.append(f"Best controller by median nominal cost: **{best['controller']}** ({fmt(best['cost_median'])}, "
                   f"{best['itae_floor_ratio']:.2f}x the ITAE floor).")
    return out


def claims_section(runs: pd.DataFrame, nominal: pd.DataFrame, extra: list[str] = (),
                   tested: pd.DataFrame | None = None, known: dict | None = None) -> list[str]:
    """The leaderboard's section on the paper's claims; ``extra``: further lines (the robust track's)."""
    lines = [*claims(runs, nominal, tested, known), *extra]
    return ["## What the paper claims, and what holds here", "", *[f"- {line}" for line in lines], ""]


def beta_section(runs: pd.DataFrame) -> list[str]:
    """LMPSO's Levy index: the paper's sensitivity figure as a table."""
    md = _section("LMPSO's Levy index (the paper's sensitivity figure)",
                  "LMPSO with exact symmetric stable Levy steps (`steps=\"stable\"`, Chambers-Mallows-Stuck) at each "
                  "index, on the same seeds: Mantegna's generator, the paper's and LMPSO's default, gives no step at "
                  "all at beta = 2. The main `lmpso` (Mantegna, beta = 1.5) for comparison.")
    rows = []
    for label, beta, steps in [(beta_label(b), str(b), "stable") for b in SENSITIVITY_BETAS] + [("lmpso", "1.5", "Mantegna")]:
        group = ok_runs(runs, label, "nominal")
        if len(group):
            rows.append([beta, steps, str(len(group)), values_cell(group["cost"].to_numpy()),
                         values_cell(group["settling_time_s"].to_numpy())])
    if rows:
        md.append(markdown_table(["beta", "steps", "n", "nominal cost", "settling time s"], rows))
        md.append("")
    return md


def elite_section(runs: pd.DataFrame, popsize: int = 20) -> list[str]:
    """LMPSO's elite pool: its size against the paper's 10 %, a table and the Kruskal-Wallis test."""
    rows, costs = [], {}
    for fraction in ELITE_FRACTIONS:
        label = elite_label(fraction)
        group = ok_runs(runs, label, "nominal")
        if len(group):
            costs[f"{fraction * 100:g} %"] = group["cost"].to_numpy()
            rows.append([f"{fraction * 100:g} %" + (" (the paper's)" if fraction == PAPER_ELITE_FRACTION else ""),
                         str(max(1, round(fraction * popsize))), label, str(len(group)),
                         values_cell(group["cost"].to_numpy()), values_cell(group["settling_time_s"].to_numpy())])
    if len(rows) < 2:
        return []
    md = _section("LMPSO's elite pool (the paper's 10 %)",
                  "LMPSO with the pool fraction `elite_fraction` at each value, on the same seeds and budget (the "
                  f"paper's {PAPER_ELITE_FRACTION * 100:g} % is the main `lmpso`; a pool of one particle, 5 % of "
                  f"{popsize}, is the single best, IPSO's guide, with LMPSO's Levy jumps kept). The pool acts from the "
                  "first move, so the runs of one seed part at once and the tests are unpaired: each fraction against "
                  "the paper's is a claim above (Mann-Whitney U, Hodges-Lehmann shift, Holm over the claims).")
    md.append(markdown_table(["pool fraction", "particles", "controller", "n", "nominal cost", "settling time s"], rows))
    md.append("")
    sentence = rank_sentence(costs, "the pool fractions (nominal cost, unpaired)")
    if sentence:
        md += [sentence, ""]
    return md


def _section(title: str, text: str) -> list[str]:
    return [f"## {title}", "", text, ""]


def table3_section(runs: pd.DataFrame) -> list[str]:
    """The paper's Table 3 beside the median runs of our stand-ins for its schemes."""
    md = _section("The paper's Table 3 beside ours",
                  "Different set-ups: the paper's numbers come from its own Simulink model, whose rule base, membership "
                  "functions and PID form it does not give; ours from the benchmark definition in `docs/benchmark.md`. "
                  "The paper reports one run per scheme; our C/D/E are the median runs (by nominal cost) of 30 seeds of "
                  "PSO, IPSO and LMPSO. Our A is the Ziegler-Nichols PID; our B, the \"empirical fuzzy\", is a gain set "
                  "chosen by hand (`DEFAULT_GAINS`, docs/baselines.md), not the paper's, which it does not give. "
                  "Nominal mode.")
    rows = []
    for letter, (name, over, settle, itae) in PAPER_TABLE.items():
        controller = SCHEMES[letter]
        ours = ["-", "-", "-"]
        if ((runs["controller"] == controller) & (runs["status"] == "ok")).any():
            r = median_run(runs, controller)
            ours = [fmt(r["overshoot_pct"]), fmt(r["settling_time_s"]), fmt(r["itae"])]
        rows.append([f"{letter}: {name}", f"{over:.2f}", f"{settle:.1f}", f"{itae:.3g}", controller, *ours])
    md.append(markdown_table(["scheme", "paper overshoot %", "paper settling s", "paper ITAE", "ours",
                               "our overshoot %", "our settling s", "our ITAE"], rows))
    md.append("")
    md += _table3_orders(runs)
    return md


def _table3_orders(runs: pd.DataFrame) -> list[str]:
    """The ITAE order of the schemes, the paper's against ours, and the paper's own arithmetic."""
    paper_order = " > ".join(sorted(PAPER_TABLE, key=lambda k: -PAPER_TABLE[k][3]))
    ours = {letter: median_run(runs, c)["itae"] for letter, c in SCHEMES.items()
            if ((runs["controller"] == c) & (runs["status"] == "ok")).any()}
    lines = [f"ITAE from worst to best: the paper {paper_order}"]
    if len(ours) == len(SCHEMES):
        lines[0] += f"; ours {' > '.join(sorted(ours, key=lambda k: -ours[k]))}"
    settle = {k: v[2] for k, v in PAPER_TABLE.items()}
    vs_c, vs_d = (1 - settle["E"] / settle["C"]) * 100, (1 - settle["E"] / settle["D"]) * 100
    lines[0] += (f". The paper's own Table 3 gives LMPSO's settling time {vs_c:.1f} % shorter than standard PSO's "
                 f"and {vs_d:.1f} % shorter than IPSO's; its text says 46.7 % and 42.5 %.")
    return [lines[0], ""]
