"""Turn the run records into ``runs.csv``, ``leaderboard.md`` / ``.csv`` and the figures."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pandas as pd

from thermal_env import GAIN_NAMES, METRIC_NAMES, MODES, physical_floor

from . import plots, stats
from .plan import SENSITIVITY_BETAS, beta_label, is_beta_variant

__all__ = ["runs_table", "write_report", "PAPER_TABLE"]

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
TABLE_METRICS = ("cost", "itae", "settling_time_s", "overshoot_pct")


def runs_table(records: list[dict]) -> pd.DataFrame:
    """One row per (controller, seed, mode): every metric, the gain set, budget, time, versions."""
    rows = []
    for rec in records:
        spec = rec["spec"]
        base = {
            "controller": spec["label"], "kind": spec["kind"], "name": spec["name"], "seed": spec["seed"],
            "objective": spec["objective"], "budget": spec["budget"], "status": rec["status"], "error": rec["error"],
        }
        gains = rec.get("gains") or [math.nan] * 8
        tail = {**{f"gain_{n}": g for n, g in zip(GAIN_NAMES, gains, strict=True)},
                "wall_time_s": rec["wall_time_s"], "versions": ";".join(f"{k}={v}" for k, v in rec["versions"].items()),
                "config_hash": rec["key"]}
        for mode in MODES:
            metrics = (rec.get("metrics") or {}).get(mode, {})
            rows.append({**base, "mode": mode, **{m: metrics.get(m, math.nan) for m in METRIC_NAMES}, **tail})
    table = pd.DataFrame(rows)
    order = {"optimizer": 0, "baseline": 1, "ppo": 2}
    table["_kind"] = table["kind"].map(order)
    table["_mode"] = table["mode"].map({m: i for i, m in enumerate(MODES)})
    table = table.sort_values(["_kind", "controller", "seed", "_mode"]).drop(columns=["_kind", "_mode"])
    return table.reset_index(drop=True)


def _fmt(value: float) -> str:
    if not np.isfinite(value):
        return "inf" if value > 0 else ("nan" if np.isnan(value) else "-inf")
    if abs(value) >= 1e4:
        return f"{value:,.0f}"
    return f"{value:.4g}" if abs(value) >= 1 else f"{value:.3g}"


def _cell(med: float, q1: float, q3: float, n: int) -> str:
    """``median [q1, q3]``, or the value alone for a single run."""
    if n == 1:
        return _fmt(med)
    return f"{_fmt(med)} [{_fmt(q1)}, {_fmt(q3)}]"


def _summary_cell(row: pd.Series, metric: str) -> str:
    return _cell(row[f"{metric}_median"], row[f"{metric}_q1"], row[f"{metric}_q3"], row["n"])


def _values_cell(values: np.ndarray) -> str:
    return _cell(*stats.summarise(values), len(values))


def _ok(runs: pd.DataFrame, controller: str, mode: str) -> pd.DataFrame:
    """The successful runs of ``controller`` in ``mode``."""
    return runs[(runs["controller"] == controller) & (runs["mode"] == mode) & (runs["status"] == "ok")]


def _main_experiment(runs: pd.DataFrame) -> pd.DataFrame:
    """All runs but the beta-sensitivity variants of LMPSO."""
    return runs[~runs["controller"].map(is_beta_variant)]


def _p_text(p: float) -> str:
    if not np.isfinite(p):
        return "n/a"
    return f"{p:.1e}" if p < 1e-3 else f"{p:.3f}"


def mode_table(runs: pd.DataFrame, mode: str, reference: str = "lmpso") -> pd.DataFrame:
    """The leaderboard of one mode: one row per controller (main experiment only)."""
    data = _main_experiment(runs)
    data = data[data["mode"] == mode]
    floor = physical_floor(mode)
    ok = data[data["status"] == "ok"]
    optimizer_costs = {c: g["cost"].to_numpy() for c, g in ok[ok["kind"] == "optimizer"].groupby("controller")}
    ref = optimizer_costs.get(reference, np.array([]))
    others = {c: v for c, v in optimizer_costs.items() if c != reference}
    raw = stats.mann_whitney_vs(ref, others)
    adjusted = stats.holm(raw)
    rows = []
    for controller, group in data.groupby("controller"):
        good = group[group["status"] == "ok"]
        row = {"mode": mode, "controller": controller, "kind": group["kind"].iloc[0], "n": len(good),
               "n_failed": int((group["status"] != "ok").sum())}
        for metric in (*TABLE_METRICS, "peak_deviation", "recovery_time_s"):
            med, q1, q3 = stats.summarise(good[metric].to_numpy())
            row[f"{metric}_median"], row[f"{metric}_q1"], row[f"{metric}_q3"] = med, q1, q3
        row["itae_floor_ratio"] = row["itae_median"] / floor["itae"]
        row["settling_floor_ratio"] = row["settling_time_s_median"] / floor["settling_time_s"]
        row["p_vs_lmpso"] = raw.get(controller, np.nan)
        row["p_vs_lmpso_holm"] = adjusted.get(controller, np.nan)
        rows.append(row)
    table = pd.DataFrame(rows).sort_values(["cost_median", "controller"]).reset_index(drop=True)
    table.insert(0, "rank", np.arange(1, len(table) + 1))
    return table


def _markdown_table(headers: list[str], rows: list[list[str]]) -> str:
    lines = ["| " + " | ".join(headers) + " |", "|" + "|".join("---" for _ in headers) + "|"]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines)


def _median_run(runs: pd.DataFrame, controller: str) -> pd.Series:
    """The run of ``controller`` whose nominal cost is the median (lower middle for even n)."""
    ordered = _ok(runs, controller, "nominal").sort_values(["cost", "seed"])
    return ordered.iloc[(len(ordered) - 1) // 2]


def _gains(row: pd.Series) -> np.ndarray:
    return row[[f"gain_{n}" for n in GAIN_NAMES]].to_numpy(dtype=float)


def claims(runs: pd.DataFrame, nominal: pd.DataFrame) -> list[str]:
    """Sentences saying which of the paper's claims hold here, with the numbers."""
    med = nominal.set_index("controller")
    out = []
    if {"pso", "ipso", "lmpso"} <= set(med.index):
        c = {k: med.loc[k, "cost_median"] for k in ("pso", "ipso", "lmpso")}
        order = " < ".join(sorted(c, key=c.get))
        holds = c["lmpso"] < c["ipso"] < c["pso"]
        p_i, p_p = med.loc["ipso", "p_vs_lmpso_holm"], med.loc["pso", "p_vs_lmpso_holm"]
        out.append(
            f"**LMPSO < IPSO < PSO in cost: {'holds' if holds else 'does not hold'} here.** Median nominal cost: "
            f"PSO {_fmt(c['pso'])}, IPSO {_fmt(c['ipso'])}, LMPSO {_fmt(c['lmpso'])} (order {order}); "
            f"Holm-corrected Mann-Whitney p of LMPSO vs IPSO {_p_text(p_i)}, vs PSO {_p_text(p_p)}."
        )
        s = {k: med.loc[k, "settling_time_s_median"] for k in ("pso", "ipso", "lmpso")}
        vs_ipso = (1 - s["lmpso"] / s["ipso"]) * 100
        vs_pso = (1 - s["lmpso"] / s["pso"]) * 100
        holds = vs_ipso >= 35 and vs_pso >= 35
        out.append(
            f"**\"About 40 % faster settling\": {'holds' if holds else 'does not hold'} here.** Median settling time: "
            f"PSO {_fmt(s['pso'])} s, IPSO {_fmt(s['ipso'])} s, LMPSO {_fmt(s['lmpso'])} s: LMPSO settles "
            f"{_faster(vs_ipso)} than IPSO and {_faster(vs_pso)} than PSO (the paper: 42.5 % and 46.7 % faster)."
        )
    betas = {}
    for beta in SENSITIVITY_BETAS:
        sel = _ok(runs, beta_label(beta), "nominal")
        if len(sel):
            betas[str(beta)] = float(np.median(sel["cost"]))
    if len(betas) == 3:
        best = min(betas, key=betas.get)
        out.append(
            f"**beta = 1.5 is the best Levy index: {'holds' if best == '1.5' else 'does not hold'} here.** Median "
            f"nominal cost for beta = 1.0 / 1.5 / 2.0: {_fmt(betas['1.0'])} / {_fmt(betas['1.5'])} / "
            f"{_fmt(betas['2.0'])} (at beta = 2 Mantegna's sigma_u is 0, so that variant never mutates)."
        )
    if "lmpso" in med.index:
        best = nominal.iloc[0]
        out.append(f"Best controller by median nominal cost: **{best['controller']}** ({_fmt(best['cost_median'])}, "
                   f"{best['itae_floor_ratio']:.2f}x the ITAE floor).")
    return out


def _faster(percent: float) -> str:
    return f"{percent:.1f} % faster" if percent >= 0 else f"{-percent:.1f} % slower"


def write_report(records: list[dict], out: Path, config: dict, wall_time_s: float) -> dict[str, Path]:
    """Write runs.csv, leaderboard.csv, leaderboard.md, convergence_median.csv and the PNGs."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    runs = runs_table(records)
    runs.to_csv(out / "runs.csv", index=False)
    tables = {mode: mode_table(runs, mode) for mode in MODES}
    pd.concat(tables.values()).to_csv(out / "leaderboard.csv", index=False)

    ok_opt = [r for r in records if r["status"] == "ok" and r["spec"]["kind"] == "optimizer"]
    histories: dict[str, list] = {}
    for rec in ok_opt:
        histories.setdefault(rec["spec"]["label"], []).append(rec["history"])
    histories_arr = {k: np.array(v) for k, v in histories.items() if not is_beta_variant(k)}
    conv_rows = []
    for label, runs_h in sorted(histories_arr.items()):
        q1, med, q3 = np.quantile(runs_h, [0.25, 0.5, 0.75], axis=0)
        conv_rows += [{"optimizer": label, "evaluation": i + 1, "median": m, "q1": a, "q3": b}
                      for i, (m, a, b) in enumerate(zip(med, q1, q3, strict=True))]
    pd.DataFrame(conv_rows).to_csv(out / "convergence_median.csv", index=False)

    files = _figures(runs, histories, histories_arr, out)
    (out / "leaderboard.md").write_text(_markdown(runs, tables, config, wall_time_s, files))
    return {"runs": out / "runs.csv", "leaderboard": out / "leaderboard.md", **files}


def _figures(runs, histories, histories_arr, out: Path) -> dict[str, Path]:
    files = {}
    floor = physical_floor("nominal")["itae"]
    if histories_arr:
        files["convergence"] = out / "convergence.png"
        plots.convergence(histories_arr, files["convergence"], floor)
        final = {k: v[:, -1] for k, v in histories_arr.items()}
        files["final_costs"] = out / "final_costs.png"
        plots.final_costs(final, files["final_costs"], floor)
    schemes = {}
    for letter, controller in SCHEMES.items():
        if ((runs["controller"] == controller) & (runs["status"] == "ok")).any():
            schemes[f"{letter}: {controller}"] = _gains(_median_run(runs, controller))
    if schemes:
        for mode, name, title in (("nominal", "step_nominal.png", "Step responses (median run of each scheme), nominal"),
                                  ("disturbance", "disturbance.png", "20 % load loss at 400 s (median runs)"),
                                  ("composite", "composite.png", "Perturbed plant: K -10 %, T +25 % (median runs)")):
            files[mode] = out / name
            plots.responses(schemes, mode, files[mode], title)
    betas = {}
    for beta in SENSITIVITY_BETAS:
        if beta_label(beta) in histories:
            betas[f"beta={beta}"] = np.array(histories[beta_label(beta)])[:, -1]
    if len(betas) == 3:
        files["beta"] = out / "beta_sensitivity.png"
        plots.beta_sensitivity(betas, files["beta"])
    return files


def _markdown(runs: pd.DataFrame, tables: dict[str, pd.DataFrame], config: dict, wall_time_s: float,
              files: dict[str, Path]) -> str:
    md = ["# ThermalFOPDT-v0 leaderboard", ""]
    compute = sum(float(t) for t in runs.drop_duplicates("config_hash")["wall_time_s"])
    setting = json.dumps({k: config[k] for k in ("seeds", "budget", "objective")})
    md.append(
        f"Generated by `thermal-bench leaderboard` with `{setting}`: {runs['config_hash'].nunique()} runs, "
        f"{config.get('from_store', 0)} of them from the run store; wall time {wall_time_s:.0f} s on "
        f"{config.get('jobs', 1)} processes, {compute:.0f} s of run time in all. Every optimiser tunes the 8 gains with "
        f"a budget of {config['budget']} evaluations of the `{config['objective']}` objective, once per seed; the best "
        "gain set of each run is then evaluated in every mode. Baselines are deterministic (n = 1); each PPO agent is "
        "one training run (n = 1). Cells are median [first quartile, third quartile] over seeds."
    )
    md.append("")
    if "nominal" in tables:
        md.append("## What the paper claims, and what holds here")
        md.append("")
        md += [f"- {line}" for line in claims(runs, tables["nominal"])]
        md.append("")
    for mode, table in tables.items():
        floor = physical_floor(mode)
        md.append(f"## Mode `{mode}`")
        md.append("")
        floor_text = f"ITAE floor {floor['itae']:.0f}, settling-time floor {floor['settling_time_s']:.1f} s"
        if "peak_deviation" in floor:
            floor_text += f", peak-deviation reference {floor['peak_deviation']:.3f} degC (from steady state)"
        md.append(f"Physical floors (no controller can beat them): {floor_text}.")
        md.append("")
        headers = ["rank", "controller", "kind", "n", "cost", "ITAE", "settling time s", "overshoot %"]
        if mode == "disturbance":
            headers += ["peak deviation degC", "recovery s"]
        headers += ["ITAE / floor", "settling / floor", "p vs LMPSO (Holm)"]
        rows = []
        for _, r in table.iterrows():
            cells = [str(r["rank"]), r["controller"] + (f" ({r['n_failed']} failed)" if r["n_failed"] else ""),
                     r["kind"], str(r["n"])]
            cells += [_summary_cell(r, m) for m in TABLE_METRICS]
            if mode == "disturbance":
                cells += [_summary_cell(r, "peak_deviation"), _summary_cell(r, "recovery_time_s")]
            cells += [f"{r['itae_floor_ratio']:.2f}", f"{r['settling_floor_ratio']:.2f}", _p_text(r["p_vs_lmpso_holm"])]
            rows.append(cells)
        md.append(_markdown_table(headers, rows))
        md.append("")
        main = _main_experiment(runs)
        main = main[(main["mode"] == mode) & (main["kind"] == "optimizer") & (main["status"] == "ok")]
        pivot = main.pivot_table(index="seed", columns="controller", values="cost")
        stat, p, ranks = stats.friedman(pivot)
        if np.isfinite(p):
            md.append(f"Friedman test across optimisers (seeds as blocks): chi2 = {stat:.1f}, p = {_p_text(p)}. "
                      "Mean ranks (1 = best): " + ", ".join(f"{k} {v:.2f}" for k, v in ranks.items()) + ".")
        else:
            md.append(f"Friedman test across optimisers: not computed; it needs at least 3 optimisers and 2 seeds "
                      f"(here {pivot.shape[1]} and {pivot.shape[0]}).")
        md.append("")
    md.append("## LMPSO's Levy index (the paper's sensitivity figure)")
    md.append("")
    rows = []
    for beta in SENSITIVITY_BETAS:
        group = _ok(runs, beta_label(beta), "nominal")
        if len(group):
            rows.append([str(beta), str(len(group)), _values_cell(group["cost"].to_numpy()),
                         _values_cell(group["settling_time_s"].to_numpy())])
    if rows:
        md.append(_markdown_table(["beta", "n", "nominal cost", "settling time s"], rows))
        md.append("")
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
            r = _median_run(runs, controller)
            ours = [_fmt(r["overshoot_pct"]), _fmt(r["settling_time_s"]), _fmt(r["itae"])]
        rows.append([f"{letter}: {name}", f"{over:.2f}", f"{settle:.1f}", f"{itae:.3g}", controller, *ours])
    md.append(_markdown_table(["scheme", "paper overshoot %", "paper settling s", "paper ITAE", "ours",
                               "our overshoot %", "our settling s", "our ITAE"], rows))
    md.append("")
    failed = runs[runs["status"] != "ok"].drop_duplicates("config_hash")
    if len(failed):
        md.append("## Failed runs")
        md.append("")
        md += [f"- {r['controller']} seed {r['seed']}: {r['error']}" for _, r in failed.iterrows()]
        md.append("")
    if files:
        md.append("## Figures")
        md.append("")
        for key, path in files.items():
            md.append(f"![{key}]({path.name})")
            md.append("")
    md.append("Raw data: `runs.csv` (one row per controller, seed and mode), `leaderboard.csv`, `convergence_median.csv`.")
    return "\n".join(md) + "\n"
