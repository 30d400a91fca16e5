"""The paper's claims, each tested on the runs and worded by one rule.

A claim says that LMPSO (or beta = 1.5, or the 10 % elite pool) gives a lower value of a metric
than a comparator, in a mode (or a higher one: the convergence claims, on ``runs_table``'s
convergence measures). It is tested with ``stats.compare``: paired by seed (Wilcoxon signed-rank)
where the two runs of a seed are one computation until the compared option acts (the Levy-index
claims), unpaired (Mann-Whitney U, Hodges-Lehmann shift) otherwise (LMPSO against IPSO or PSO,
the pool fractions: ``tables.coupled``); Holm-corrected over the claims tested here (the declared
family), and gets one verdict:

* **impossible here**: the claimed value lies beyond the physical floor of the metric (the
  paper's "42.5 % faster than IPSO" would settle below the settling-time floor);
* **holds**: significant (Holm p < 0.05), in the claimed direction (lower, or for the two
  convergence claims higher);
* **contradicted**: significant, the other way;
* **not detectable**: not significant, with the direction of the estimate (the shift: median
  paired difference or Hodges-Lehmann shift): "the estimate points for the claim" or "against the
  claim", "the estimate and its whole 95 % interval point ..." when the interval excludes zero
  too, or "the estimate is zero"; the shift and its interval say how large an effect the data
  leave room for.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from thermal_env import physical_floor

from . import stats
from .plan import ELITE_FRACTIONS, PAPER_ELITE_FRACTION, beta_label, elite_label
from .tables import fmt, p_text, paired_by_seed

__all__ = ["Claim", "CLAIMS", "evaluate_claims", "claims_lines", "constriction_line", "not_detectable_text", "ALPHA"]

ALPHA = 0.05


@dataclass(frozen=True)
class Claim:
    """``candidate`` has a lower ``metric`` than ``comparator`` in ``mode`` (optionally by ``fraction``)."""

    text: str  # the paper's words
    metric: str
    mode: str
    candidate: str
    comparator: str
    fraction: float = 0.0  # the claimed relative reduction (0.425: "42.5 % faster")
    degradation_from: str = ""  # test metric(mode) - metric(degradation_from) instead of the metric
    higher: bool = False  # the claim is that the candidate's value is higher


#: The paper's claims that the runs can test (abstract, section 4 and the conclusion).
CLAIMS = (
    Claim("an optimal ITAE: lower than IPSO's", "itae", "nominal", "lmpso", "ipso"),
    Claim("an optimal ITAE: lower than standard PSO's", "itae", "nominal", "lmpso", "pso"),
    Claim("settling 42.5 % faster than IPSO", "settling_time_s", "nominal", "lmpso", "ipso", 0.425),
    Claim("settling 46.7 % faster than standard PSO", "settling_time_s", "nominal", "lmpso", "pso", 0.467),
    Claim("beta = 1.5 beats beta = 1.0 (the sensitivity figure; stable steps)", "cost", "nominal", beta_label(1.5),
          beta_label(1.0)),
    Claim("beta = 1.5 beats beta = 2.0 (the sensitivity figure; stable steps)", "cost", "nominal", beta_label(1.5),
          beta_label(2.0)),
    *(Claim(f"an elite pool of {PAPER_ELITE_FRACTION * 100:g} % beats one of {fraction * 100:g} %"
            + (" (one particle of 20: the single best, IPSO's guide)" if round(fraction * 20) <= 1 else ""), "cost",
            "nominal", elite_label(PAPER_ELITE_FRACTION), elite_label(fraction))
      for fraction in ELITE_FRACTIONS if fraction != PAPER_ELITE_FRACTION),
    Claim("under the 20 % load loss, a smaller temperature deviation than IPSO", "peak_deviation", "disturbance",
          "lmpso", "ipso"),
    Claim("under the load loss, a faster recovery than IPSO", "recovery_time_s", "disturbance", "lmpso", "ipso"),
    Claim("under model mismatch (K -10 %, T +25 %), a smaller ITAE degradation than IPSO", "itae", "composite",
          "lmpso", "ipso", degradation_from="nominal"),
    Claim("under model mismatch, a lower cost than IPSO", "cost", "composite", "lmpso", "ipso"),
    Claim("Levy jumps escape a stall (3 batches without a new best) more often than IPSO's ordinary moves",
          "stall_escape_rate", "nominal", "lmpso", "ipso", higher=True),
    Claim("LMPSO resolves standard PSO's premature convergence: its last new best comes later",
          "last_improvement_eval", "nominal", "lmpso", "pso", higher=True),
)


def _series(runs: pd.DataFrame, controller: str, claim: Claim) -> pd.Series:
    ok = runs[(runs["controller"] == controller) & (runs["status"] == "ok")]
    values = ok[ok["mode"] == claim.mode].set_index("seed")[claim.metric]
    if claim.degradation_from:
        values = values - ok[ok["mode"] == claim.degradation_from].set_index("seed")[claim.metric]
    return values


def evaluate_claims(runs: pd.DataFrame, claims: tuple[Claim, ...] = CLAIMS,
                    known: dict[Claim, stats.Comparison] | None = None) -> pd.DataFrame:
    """One row per claim whose controllers have runs: the numbers and the verdict.

    ``known`` holds comparisons already made on ``runs`` (it is filled in as they are made): a
    second family that shares claims with the first (:func:`constriction_line`) reuses them.
    """
    known = {} if known is None else known
    tested = [(claim, _series(runs, claim.candidate, claim), _series(runs, claim.comparator, claim)) for claim in claims]
    tested = [(claim, cand, comp) for claim, cand, comp in tested if len(cand) >= 2 and len(comp) >= 2]
    todo = {claim: (cand, comp) for claim, cand, comp in tested if claim not in known}  # on threads, at once
    jobs = [(cand, comp, paired_by_seed(runs, claim.candidate, claim.comparator)) for claim, (cand, comp) in todo.items()]
    known.update(zip(todo, stats.compare_many(jobs), strict=True))
    rows = []
    for claim, cand, comp in tested:
        c = known[claim]
        target = float(np.median(comp)) * (1.0 - claim.fraction) if claim.fraction else np.nan
        floor = physical_floor(claim.mode).get(claim.metric, np.nan) if claim.fraction else np.nan
        rows.append({"claim": claim.text, "metric": claim.metric, "mode": claim.mode,
                     "degradation_from": claim.degradation_from, "candidate": claim.candidate,
                     "comparator": claim.comparator, "test": c.test, "n": c.n, "n_ref": c.n_reference,
                     "candidate_median": float(cand.median()), "comparator_median": float(comp.median()),
                     "median_diff": c.median_diff, "diff_low": c.median_diff_ci[0], "diff_high": c.median_diff_ci[1],
                     "p": c.p_value, "claimed_value": target, "floor": floor, "higher": claim.higher})
    table = pd.DataFrame(rows)
    if table.empty:
        return table
    adjusted = stats.holm(dict(enumerate(table["p"])))
    table["p_holm"] = [adjusted[i] for i in range(len(table))]
    table["verdict"] = [_verdict(r) for _, r in table.iterrows()]
    return table


def _verdict(r: pd.Series) -> str:
    if np.isfinite(r["claimed_value"]) and r["claimed_value"] < r["floor"]:
        return "impossible here"
    if np.isfinite(r["p_holm"]) and r["p_holm"] < ALPHA:
        return "holds" if (r["median_diff"] > 0) == bool(r["higher"]) else "contradicted"
    return not_detectable_text(r["median_diff"], r["diff_low"], r["diff_high"], bool(r["higher"]))


def not_detectable_text(estimate: float, low: float, high: float, higher: bool) -> str:
    """"not detectable" with the direction of ``estimate`` (candidate minus comparator, with its 95 %
    interval [``low``, ``high``]) relative to a claim that the candidate's value is lower (or, with
    ``higher``, higher)."""
    if not np.isfinite(estimate):
        return "not detectable"
    if estimate == 0:
        return "not detectable; the estimate is zero"
    side = "for" if (estimate > 0) == higher else "against"
    whole = (low > 0 or high < 0) and (low > 0) == (estimate > 0)
    return f"not detectable; the estimate {'and its whole 95 % interval point' if whole else 'points'} {side} the claim"


def claims_lines(table: pd.DataFrame) -> list[str]:
    """One sentence per tested claim of :func:`evaluate_claims`' ``table``, for leaderboard.md."""
    lines = []
    for _, r in table.iterrows():
        what = f"{r['metric']} in `{r['mode']}`" + (f" minus in `{r['degradation_from']}`" if r["degradation_from"] else "")
        if r["test"] == "wilcoxon":
            effect, sizes, test = "paired difference", f"n = {r['n']} pairs", "Wilcoxon"
        else:
            effect, sizes, test = "Hodges-Lehmann shift", f"n = {r['n']} and {r['n_ref']}, unpaired", "Mann-Whitney"
        numbers = (f"median {what}: {r['candidate']} {fmt(r['candidate_median'])}, {r['comparator']} "
                   f"{fmt(r['comparator_median'])}; {effect} {fmt(r['median_diff'])} "
                   f"[95 % CI {fmt(r['diff_low'])}, {fmt(r['diff_high'])}], {sizes}, {test} p {p_text(r['p'])}, "
                   f"Holm p {p_text(r['p_holm'])}")
        if r["verdict"] == "impossible here":
            numbers += (f"; the claimed value, {fmt(r['claimed_value'])}, is below the physical floor "
                        f"{fmt(r['floor'])}")
        lines.append(f"**{r['claim'][0].upper()}{r['claim'][1:]}: {r['verdict']}.** {numbers}.")
    return lines


def constriction_line(runs: pd.DataFrame, ours: pd.DataFrame, known: dict[Claim, stats.Comparison] | None = None
                      ) -> list[str]:
    """Whether a verdict of ``ours`` (:func:`evaluate_claims` of ``runs``, whose comparisons ``known``
    holds) changes with the constriction PSO as the paper's "standard PSO"."""
    import dataclasses

    if not (runs["controller"] == "pso_constriction").any():
        return []
    swapped = tuple(dataclasses.replace(c, comparator="pso_constriction") if c.comparator == "pso" else c for c in CLAIMS)
    theirs = evaluate_claims(runs, swapped, known)
    if ours.empty or len(ours) != len(theirs):
        return []
    category = lambda verdict: verdict.split(";")[0]  # noqa: E731 (the direction is a detail of "not detectable")
    changed = [f"{a['claim']}: {a['verdict']} -> {b['verdict']}" for (_, a), (_, b) in zip(ours.iterrows(), theirs.iterrows(),
                                                                                           strict=True)
               if category(a["verdict"]) != category(b["verdict"])]
    return [("With the constriction PSO (`pso_constriction`) as the paper's standard PSO instead of the paper's settings, "
             + ("no verdict changes." if not changed else "these verdicts change: " + "; ".join(changed) + "."))]
