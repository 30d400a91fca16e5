"""The paper's material: its claims tested on our runs, its Table 3 beside ours, its beta figure.

Jin, "Optimized Fuzzy PID Temperature Control Strategy Based on Improved Particle Swarm
Optimization" (CAIC 2026). The general leaderboard is in ``report.py``, which calls this.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from .plan import SENSITIVITY_BETAS, beta_label
from .tables import fmt, markdown_table, median_run, ok_runs, p_text, values_cell

__all__ = ["PAPER_TABLE", "SCHEMES", "claims", "claims_section", "beta_section", "table3_section"]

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


def claims(runs: pd.DataFrame, nominal: pd.DataFrame) -> list[str]:
    """Sentences saying which of the paper's claims hold here, with the numbers."""
    med = nominal.set_index("controller")
    out = []
    if {"pso", "ipso", "lmpso"} <= set(med.index):
        c = {k: med.loc[k, "cost_median"] for k in ("pso", "ipso", "lmpso")}
        order = " < ".join(sorted(c, key=c.get))
        holds = c["lmpso"] < c["ipso"] < c["pso"]
        p_i, p_p = med.loc["ipso", "p_vs_ref_holm"], med.loc["pso", "p_vs_ref_holm"]
        out.append(
            f"**LMPSO < IPSO < PSO in cost: {'holds' if holds else 'does not hold'} here.** Median nominal cost: "
            f"PSO {fmt(c['pso'])}, IPSO {fmt(c['ipso'])}, LMPSO {fmt(c['lmpso'])} (order {order}); "
            f"paired Wilcoxon p of LMPSO vs IPSO {p_text(p_i)}, vs PSO {p_text(p_p)} (Holm over the whole family)."
        )
        s = {k: med.loc[k, "settling_time_s_median"] for k in ("pso", "ipso", "lmpso")}
        vs_ipso = (1 - s["lmpso"] / s["ipso"]) * 100
        vs_pso = (1 - s["lmpso"] / s["pso"]) * 100
        holds = vs_ipso >= 35 and vs_pso >= 35
        out.append(
            f"**\"About 40 % faster settling\": {'holds' if holds else 'does not hold'} here.** Median settling time: "
            f"PSO {fmt(s['pso'])} s, IPSO {fmt(s['ipso'])} s, LMPSO {fmt(s['lmpso'])} s: LMPSO settles "
            f"{_faster(vs_ipso)} than IPSO and {_faster(vs_pso)} than PSO (the paper: 42.5 % and 46.7 % faster)."
        )
    betas = {}
    for beta in SENSITIVITY_BETAS:
        sel = ok_runs(runs, beta_label(beta), "nominal")
        if len(sel):
            betas[str(beta)] = float(np.median(sel["cost"]))
    if len(betas) == 3:
        best = min(betas, key=betas.get)
        out.append(
            f"**beta = 1.5 is the best Levy index: {'holds' if best == '1.5' else 'does not hold'} here.** Median "
            f"nominal cost for beta = 1.0 / 1.5 / 2.0: {fmt(betas['1.0'])} / {fmt(betas['1.5'])} / "
            f"{fmt(betas['2.0'])} (at beta = 2 Mantegna's sigma_u is 0, so that variant never mutates)."
        )
    if "lmpso" in med.index:
        best = nominal.iloc[0]
        out.append(f"Best controller by median nominal cost: **{best['controller']}** ({fmt(best['cost_median'])}, "
                   f"{best['itae_floor_ratio']:.2f}x the ITAE floor).")
    return out


def _faster(percent: float) -> str:
    return f"{percent:.1f} % faster" if percent >= 0 else f"{-percent:.1f} % slower"


def claims_section(runs: pd.DataFrame, nominal: pd.DataFrame) -> list[str]:
    """The leaderboard's section on the paper's claims."""
    return ["## What the paper claims, and what holds here", "", *[f"- {line}" for line in claims(runs, nominal)], ""]


def beta_section(runs: pd.DataFrame) -> list[str]:
    """LMPSO's Levy index: the paper's sensitivity figure as a table."""
    md = []
    md.append("## LMPSO's Levy index (the paper's sensitivity figure)")
    md.append("")
    rows = []
    for beta in SENSITIVITY_BETAS:
        group = ok_runs(runs, beta_label(beta), "nominal")
        if len(group):
            rows.append([str(beta), str(len(group)), values_cell(group["cost"].to_numpy()),
                         values_cell(group["settling_time_s"].to_numpy())])
    if rows:
        md.append(markdown_table(["beta", "n", "nominal cost", "settling time s"], rows))
        md.append("")
    return md


def table3_section(runs: pd.DataFrame) -> list[str]:
    """The paper's Table 3 beside the median runs of our stand-ins for its schemes."""
    md = []
    md.append("## The paper's Table 3 beside ours")
    md.append("")
    md.append("Different set-ups: the paper's numbers come from its own Simulink model, whose rule base, membership "
              "functions and PID form it does not give; ours from the benchmark definition in `docs/benchmark.md`. "
              "Our schemes: A = Ziegler-Nichols PID, B = empirical fuzzy, C/D/E = the median run (by nominal cost) of "
              "PSO, IPSO and LMPSO. Nominal mode.")
    md.append("")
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
    return md
