"""README's findings table, filled from the runs: ``results/findings.md``.

The leaderboard writes the table with every number taken from the same data frames as
``leaderboard.md`` (the claims' table, the mode tables, the robust and long-budget
comparisons); README quotes it between the markers ``<!-- findings:begin -->`` and
``<!-- findings:end -->``, and ``tests/leaderboard/test_findings.py`` checks that the two are the
same text, so a number in README cannot drift from the committed run. Each row is a question a
reader brings, the answer in one sentence, and the test behind it with its effect size.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pandas as pd

from thermal_env import physical_floor

from . import stats
from .kinds.baseline import BaselineKind
from .kinds.clone import CloneKind
from .kinds.optimizer import OptimizerKind
from .kinds.rl import RLKind
from .plots import display_name
from .tables import fmt, markdown_table, p_text

__all__ = ["BEGIN", "END", "findings_markdown", "findings_rows"]

BEGIN, END = "<!-- findings:begin -->", "<!-- findings:end -->"
_HEADERS = ["question", "what this run finds", "test and effect size"]


def _claim(claims: pd.DataFrame, metric: str, comparator: str, mode: str = "nominal") -> pd.Series | None:
    rows = claims[(claims["metric"] == metric) & (claims["comparator"] == comparator) & (claims["mode"] == mode)
                  & (claims["degradation_from"] == "")] if len(claims) else claims
    return rows.iloc[0] if len(rows) else None


def _shift(r: pd.Series, unit: str = "") -> str:
    name = "paired difference" if r["test"] == "wilcoxon" else "Hodges-Lehmann shift"
    test = stats.TESTS[r["test"]].split(",")[0]
    return (f"{name} {fmt(r['median_diff'])}{unit} [95 % CI {fmt(r['diff_low'])}, {fmt(r['diff_high'])}], "
            f"{test}, Holm p {p_text(r['p_holm'])}")


def _paper_order(nominal: pd.DataFrame, claims: pd.DataFrame) -> list[str] | None:
    med = nominal.set_index("controller")["cost_median"]
    itae = _claim(claims, "itae", "ipso")
    if itae is None or not {"pso", "ipso", "lmpso"} <= set(med.index):
        return None
    ranked = sorted(("pso", "ipso", "lmpso"), key=med.get)
    order = " < ".join(display_name(c) for c in ranked)
    answer = "Yes" if ranked[0] == "lmpso" and itae["verdict"] == "holds" else ("No" if ranked[0] != "lmpso" else "Not shown")
    return ["Does LMPSO beat IPSO and PSO (the paper's Table 3)?",
            f"{answer}: median nominal cost IPSO {fmt(med['ipso'])}, PSO {fmt(med['pso'])}, LMPSO {fmt(med['lmpso'])} "
            f"({order}); LMPSO's lower ITAE than IPSO's is *{itae['verdict']}*",
            f"ITAE, LMPSO minus IPSO: {_shift(itae)}; n = {itae['n']} and {itae['n_ref']}"]


def _settling(claims: pd.DataFrame) -> list[str] | None:
    rows = claims[claims["metric"] == "settling_time_s"] if len(claims) else claims
    if not len(rows):
        return None
    claimed = " and ".join(f"{fmt(r['claimed_value'])} s" for _, r in rows.iterrows())
    first = rows.iloc[0]
    medians = ", ".join(f"{display_name(r['comparator'])} {fmt(r['comparator_median'])} s" for _, r in rows.iterrows())
    verdicts = sorted(set(rows["verdict"]))
    return ["Does LMPSO settle 42.5 % / 46.7 % faster?",
            f"*{' / '.join(verdicts)}*: the claimed {claimed} lie below the settling-time floor of "
            f"{fmt(first['floor'])} s; LMPSO settles in {fmt(first['candidate_median'])} s, {medians} (medians)",
            f"settling time, LMPSO minus {display_name(first['comparator'])}: {_shift(first, ' s')}"]


def _all_claims(claims: pd.DataFrame) -> list[str] | None:
    if not len(claims):
        return None
    category = claims["verdict"].str.split(";").str[0]
    against = int(claims["verdict"].str.contains("against the claim").sum())
    counts = {v: int((category == v).sum()) for v in ("holds", "impossible here", "contradicted", "not detectable")}
    held = "none holds" if counts["holds"] == 0 else f"{counts['holds']} hold"
    return [f"How many of the paper's {len(claims)} testable claims hold?",
            f"{held}: {counts['impossible here']} impossible here, {counts['contradicted']} contradicted, "
            f"{counts['not detectable']} not detectable ({against} with the estimate against the claim)",
            f"Holm over the {len(claims)} claims (one family, `docs/leaderboard.md`); each with its test, shift and "
            "interval in `results/leaderboard.md`"]


def _long_budget(runs: pd.DataFrame, groups: dict[str, dict[str, np.ndarray]], long_table: pd.DataFrame,
                 budgets: dict[str, int]) -> list[str] | None:
    if len(groups) != 2 or long_table.empty:
        return None
    _, p_long, ranks = stats.kruskal(groups["long"])
    _, _, ranks_main = stats.kruskal(groups["main"])
    order = list(ranks.sort_values().index)
    leader, n_runs = order[0], sum(map(len, groups["long"].values()))
    place = order.index("lmpso") + 1 if "lmpso" in order else None
    differ = long_table[long_table["p_vs_ref_holm"] < 0.05]
    best = long_table.set_index("controller").loc[leader] if leader in set(long_table["controller"]) else None
    effect = (f"; {display_name(leader)} minus LMPSO: shift {fmt(best['diff_vs_ref_median'])} "
              f"[{fmt(best['diff_vs_ref_low'])}, {fmt(best['diff_vs_ref_high'])}], Holm p "
              f"{p_text(best['p_vs_ref_holm'])}" if best is not None else "")
    return [f"And with ten times the budget ({budgets['long']:,} evaluations)?",
            f"{display_name(leader)} leads by mean rank ({ranks[leader]:.1f} of {n_runs} runs), LMPSO is "
            f"{_ordinal(place)}; at {budgets['main']:,} {display_name(ranks_main.idxmin())} leads",
            f"Kruskal-Wallis p {p_text(p_long)}; against LMPSO {len(differ)} of {len(long_table)} optimisers "
            f"{'differs' if len(differ) == 1 else 'differ'} after Holm{effect}"]


def _ordinal(place: int | None) -> str:
    if place is None:
        return "not ranked"
    suffix = {1: "st", 2: "nd", 3: "rd"}.get(place if place < 20 else place % 10, "th")
    return f"{place}{suffix}"


def _robust(table: pd.DataFrame, paired: pd.DataFrame) -> list[str] | None:
    if table.empty or paired.empty or "p_holm" not in paired:
        return None
    entries = table.set_index("entry")
    names = ("lmpso (robust-tuned)", "ipso (robust-tuned)")
    pair = paired.set_index("controller")
    if not set(names) <= set(entries.index) or "ipso" not in pair.index:
        return None
    from .claims import ALPHA, not_detectable_text

    r, best = pair.loc["ipso"], table.iloc[0]
    verdict = (not_detectable_text(-r["diff"], -r["high"], -r["low"], higher=False) if not r["p_holm"] < ALPHA
               else ("holds" if r["diff"] > 0 else "contradicted"))
    return ["Is LMPSO more robust on plants it was not tuned on?",
            f"On 200 held-out plants {_entry_name(best)} leads "
            f"({fmt(best['robust_test_mean_median'])}); robust-tuned LMPSO "
            f"{fmt(entries.loc[names[0], 'robust_test_mean_median'])}, IPSO "
            f"{fmt(entries.loc[names[1], 'robust_test_mean_median'])}: *{verdict}*",
            f"test-mean cost, IPSO minus LMPSO: shift {fmt(r['diff'])} [{fmt(r['low'])}, {fmt(r['high'])}], "
            f"{stats.TESTS[r['test']].split(',')[0]}, Holm p {p_text(r['p_holm'])}"]


def _entry_name(row: pd.Series) -> str:
    tuned = {"training set": "robust-tuned ", "-": ""}.get(row["tuned_on"], f"{row['tuned_on']}-tuned ")
    return f"{tuned}{display_name(row['controller'])}"


def _floors(nominal: pd.DataFrame) -> list[str] | None:
    by_kind = {kind: nominal[nominal["kind"] == kind] for kind in ("reference", OptimizerKind.name, BaselineKind.name)}
    if any(t.empty for t in by_kind.values()):
        return None
    ref, opt, rule = (t.sort_values("cost_median").iloc[0] for t in by_kind.values())
    floor = physical_floor("nominal")["itae"]
    return ["How close to the best possible does each family get?",
            f"{display_name(ref['controller'])}, which knows the model: {ref['itae_floor_ratio']:.2f}x the ITAE floor; "
            f"the best tuned fuzzy PID ({display_name(opt['controller'])}, median) {opt['itae_floor_ratio']:.2f}x; "
            f"the best tuning rule ({display_name(rule['controller'])}) {rule['itae_floor_ratio']:.2f}x",
            f"median ITAE over the physical ITAE floor ({floor:,.0f}, `thermal_env.physical_floor`)"]


def _margins(nominal: pd.DataFrame) -> list[str] | None:
    opt = nominal[(nominal["kind"] == OptimizerKind.name) & np.isfinite(nominal["ms_median"])]
    rules = nominal[(nominal["kind"] == BaselineKind.name) & np.isfinite(nominal["ms_median"])]
    if opt.empty or rules.empty or "lmpso" not in set(opt["controller"]):
        return None
    low, high = opt.loc[opt["ms_median"].idxmin()], opt.loc[opt["ms_median"].idxmax()]
    lm = float(opt.set_index("controller").loc["lmpso", "ms_median"])
    calm = rules.sort_values("ms_median").iloc[0]
    return ["Are the tuned controllers safe to deploy?",
            f"They are aggressive: median Ms {low['ms_median']:.2f} ({display_name(low['controller'])}) to "
            f"{high['ms_median']:.2f} ({display_name(high['controller'])}), LMPSO {lm:.2f}, outside the usual 1.2-2, "
            f"where {display_name(calm['controller'])} sits ({calm['ms_median']:.2f})",
            "maximum sensitivity of the loop linearised at the set-point, exact delay (`thermal_env.margins`)"]


def _rl(nominal: pd.DataFrame) -> list[str] | None:
    rl = nominal[nominal["kind"] == RLKind.name]
    if rl.empty or "lmpso" not in set(nominal["controller"]):
        return None
    best = rl.iloc[0]  # the mode table is sorted by median cost
    heater = rl[rl["controller"].str.contains("heater")]
    lmpso = nominal.set_index("controller").loc["lmpso"]
    worse = int((rl["p_vs_ref_holm"] < 0.05).sum())
    heater_text = (f"; the best heater agent ({display_name(heater.iloc[0]['controller'])}) is at "
                   f"{heater.iloc[0]['itae_floor_ratio']:.2f}x the ITAE floor" if len(heater) else "")
    clones = nominal[(nominal["kind"] == CloneKind.name) & nominal["controller"].str.contains("heater")]
    if len(heater) and len(clones):  # the bound: the agents' own network and observation, imitating the MPC
        heater_text += (f", where PPO's policy network on the same observation, imitating the MPC by DAgger, reaches "
                        f"{clones.iloc[0]['itae_floor_ratio']:.2f}x: the gap is the training's, not the policy class's")
    answer = "No" if best["p_vs_ref_holm"] < 0.05 and best["diff_vs_ref_median"] > 0 else "Not detectably worse"
    return ["Does reinforcement learning come close?",
            f"{answer}: the best agent, {display_name(best['controller'])}, has a median nominal cost of "
            f"{fmt(best['cost_median'])} against LMPSO's {fmt(lmpso['cost_median'])}{heater_text}",
            f"{display_name(best['controller'])} minus LMPSO: Hodges-Lehmann shift {fmt(best['diff_vs_ref_median'])} "
            f"[{fmt(best['diff_vs_ref_low'])}, {fmt(best['diff_vs_ref_high'])}], Mann-Whitney (unpaired, n = "
            f"{best['n']} and {int(best['n_ref'])}), Holm p {p_text(best['p_vs_ref_holm'])}; {worse} of {len(rl)} "
            "agent rows significantly worse than LMPSO"]


def findings_rows(runs: pd.DataFrame, nominal: pd.DataFrame, claims: pd.DataFrame, robust: tuple[pd.DataFrame, pd.DataFrame],
                  long_budget: tuple[dict, pd.DataFrame, dict[str, int]]) -> list[list[str]]:
    """The rows of the findings table (at most eight), each [question, answer, test and effect size].

    Parameters
    ----------
    runs : DataFrame
        ``runs.csv``'s rows of the main experiment and its sensitivity tracks.
    nominal : DataFrame
        The nominal mode's table (``tables.mode_table``).
    claims : DataFrame
        ``claims.evaluate_claims`` of ``runs``.
    robust : (DataFrame, DataFrame)
        ``robust_report.robust_table`` and ``robust_comparisons`` of every run.
    long_budget : (dict, DataFrame, dict)
        ``views.budget_groups``, ``views.long_budget_comparisons`` and the budgets by track.
    """
    makers: list[Callable[[], list[str] | None]] = [
        lambda: _paper_order(nominal, claims), lambda: _settling(claims), lambda: _all_claims(claims),
        lambda: _long_budget(runs, *long_budget), lambda: _robust(*robust), lambda: _floors(nominal),
        lambda: _margins(nominal), lambda: _rl(nominal)]
    return [row for row in (make() for make in makers) if row is not None]


def findings_markdown(rows: list[list[str]]) -> str:
    """``results/findings.md``: the table between README's markers."""
    intro = ("The findings of the committed leaderboard run, one row per question (generated by `thermal-bench "
             "leaderboard`; README quotes this table between its markers, checked by a test). The tests and "
             "families are declared in `docs/leaderboard.md`; every number is in `leaderboard.md`.")
    return "\n".join([BEGIN, markdown_table(_HEADERS, rows), END, "", intro, ""])

