"""The docs' result numbers, checked in their sentences against the committed data.

Every number of docs/benchmark.md, docs/leaderboard.md, docs/baselines.md and docs/optimizers.md
is either captured by a :class:`~tests.leaderboard.textcheck.Check` (its sentence, the data it
comes from) or spanned by an :class:`~tests.leaderboard.textcheck.Exempt` that says why it is no
result of the committed data (a definition, SPEC's constants, a dated measurement of a named
script). A new result sentence without a check fails ``test_every_number_is_checked_or_exempt``.
"""

from __future__ import annotations

import functools
import math
import re
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from tests.leaderboard.textcheck import NUM, Check, Exempt, check_failures, failures, parse_number, section, uncovered

ROOT = Path(__file__).resolve().parents[2]
DOCS = ("docs/benchmark.md", "docs/leaderboard.md", "docs/baselines.md", "docs/optimizers.md")
BENCH, BOARD, BASE, OPT = DOCS
S = r"\s+"  # a space the text may break into a new line


@functools.cache
def runs() -> pd.DataFrame:
    return pd.read_csv(ROOT / "results" / "runs.csv")


def column(controller: str, name: str = "cost", track: str = "main", mode: str = "nominal") -> np.ndarray:
    table = runs()
    rows = table[(table["controller"] == controller) & (table["track"] == track) & (table["mode"] == mode)
                 & (table["status"] == "ok")]
    return rows[name].to_numpy(dtype=float)


def median(controller: str, name: str = "cost", track: str = "main") -> float:
    return float(np.median(column(controller, name, track)))


def quartiles(controller: str) -> tuple[float, float, float]:
    q1, med, q3 = np.quantile(column(controller), [0.25, 0.5, 0.75])
    return float(med), float(q1), float(q3)


def single(controller: str, name: str = "cost", mode: str = "nominal") -> float:
    (value,) = column(controller, name, mode=mode)
    return float(value)


@functools.cache
def median_lmpso_gains() -> tuple[int, np.ndarray]:
    """The median LMPSO run of the main experiment (lower middle, as ``tables.median_run``)."""
    from leaderboard.tables import median_run, run_gains

    row = median_run(runs()[runs()["track"] == "main"], "lmpso")
    return int(row["seed"]), run_gains(row)


@functools.cache
def noisy_costs(which: str) -> tuple[float, float]:
    """The lowest and highest nominal cost over noise seeds 0-2 with 0.2 degC sensor noise."""
    from thermal_env import FuzzyPIDPolicy, evaluate_policy

    if which == "lmpso":
        policy = lambda: FuzzyPIDPolicy(median_lmpso_gains()[1])  # noqa: E731
        interface: dict = {}
    else:
        from baselines.model_based import reference_policy

        policy = lambda: reference_policy("mpc")[0]  # noqa: E731
        interface = {"action_type": "heater", "control_interval_s": reference_policy("mpc")[1]}
    costs = [evaluate_policy(policy(), "nominal", noise_std_c=0.2, seed=s, **interface)["cost"] for s in range(3)]
    return min(costs), max(costs)


@functools.cache
def gain_box() -> dict[tuple[str, str], dict[str, tuple[int, float]]]:
    """docs/gain_box.txt (the committed output of benchmarks/bench_gain_box.py): per (plant, box),
    each optimiser's runs at an edge and median cost."""
    out: dict[tuple[str, str], dict[str, tuple[int, float]]] = {}
    plant = ""
    for line in (ROOT / "docs" / "gain_box.txt").read_text().splitlines():
        if re.match(r"^\S.*: scaled upper bounds", line):
            plant = line.split(" (")[0]
        found = re.match(r"^  (\w+)\s+(\d+)/10\s+([\d,]+)\s+\(.*?\)\s+(\d+)/10\s+([\d,]+)", line)
        if found:
            name, edge, cost, edge_s, cost_s = found.groups()
            out.setdefault((plant, "SPEC's"), {})[name] = (int(edge), float(cost.replace(",", "")))
            out.setdefault((plant, "scaled"), {})[name] = (int(edge_s), float(cost_s.replace(",", "")))
    return out


BOX_ORDER = ("pso", "ipso", "lmpso", "pso_constriction", "random", "cmaes", "de")


def box_row(plant: str, box: str) -> list[float]:
    row = gain_box()[(plant, box)]
    return [row[name][0] for name in BOX_ORDER] + [row["lmpso"][1], row["cmaes"][1]]


def box_change(plant: str, name: str) -> float:
    """Per cent change of ``name``'s median cost from SPEC's box to the scaled one."""
    return 100 * (gain_box()[(plant, "scaled")][name][1] / gain_box()[(plant, "SPEC's")][name][1] - 1)


@functools.cache
def box_factor(name: str) -> float:
    """How many times lower ``name``'s median cost is in the scaled box on the delay-dominant plant."""
    return gain_box()[("delay-dominant", "SPEC's")][name][1] / gain_box()[("delay-dominant", "scaled")][name][1]


@functools.cache
def rl_search() -> pd.DataFrame:
    return pd.read_csv(ROOT / "results" / "rl" / "search.csv")


def search_row(agent: str, stage: int, variant: str) -> list[float]:
    table = rl_search()
    rows = table[(table["agent"] == agent) & (table["stage"] == stage) & (table["variant"] == variant)]
    costs = rows.sort_values("seed")["cost_600"].tolist()
    return [*costs, float(np.median(costs))]


def _box_checks() -> list[Check]:
    plants = [("fast", "fast: K 2, T 10 s, tau 2 s", "fast"), ("slow", "slow: K 1.5, T 600 s, tau 60 s", "slow"),
              ("delay", "delay-dominant: K 1, T 20 s, tau 60 s", "delay-dominant"),
              ("issue", "K 2, T 50 s, tau 7.3 s", "issue's plant")]
    checks = []
    cells = ", ".join([NUM] * 7)
    for _, label, plant in plants:
        checks.append(Check(BENCH, rf"\| {re.escape(label)} \| SPEC's \| {cells}[^|]*\| {NUM} / {NUM} \|",
                            lambda plant=plant: box_row(plant, "SPEC's"), f"gain box, {plant}, SPEC's box"))
        checks.append(Check(BENCH, rf"{re.escape(label)} \| SPEC's [^\n]*\n\| \| scaled \| {cells} \| {NUM} / {NUM} \|",
                            lambda plant=plant: box_row(plant, "scaled"), f"gain box, {plant}, scaled box"))
    checks += [
        Check(BENCH, rf"no optimiser has a gain on an edge in more than {NUM} of 10 runs on any of the four{S}plants, "
                     rf"against up to {NUM} of 10 in SPEC's",
              lambda: [max(max(box_row(p, "scaled")[:7]) for _, _, p in plants),
                       max(max(box_row(p, "SPEC's")[:7]) for _, _, p in plants)], "gain box: edges"),
        Check(BENCH, rf"LMPSO's and CMA-ES's median costs fall by {NUM} % and {NUM} % on the fast plant and by a factor"
                     rf"{S}of {NUM} and {NUM} on the delay-dominant one",
              lambda: [-box_change("fast", "lmpso"), -box_change("fast", "cmaes"), box_factor("lmpso"), box_factor("cmaes")],
              "gain box: the fast and the delay-dominant plants"),
        Check(BENCH, rf"LMPSO's and CMA-ES's medians are {NUM} % and {NUM} % higher in the scaled box",
              lambda: [box_change("issue's plant", "lmpso"), box_change("issue's plant", "cmaes")],
              "gain box: the K 2, T 50 s plant"),
    ]
    return checks


@functools.cache
def clone_curve(name: str, seed: int) -> list[float]:
    """The committed clone's nominal ITAE / floor after each DAgger iteration (its training.json)."""
    import json

    info = json.loads((ROOT / "results" / "rl" / name / f"seed-{seed}" / "training.json").read_text())
    return [p["itae_over_floor"] for p in info["curve"]]


CLONE_NAMES = ("clone_mpc_heater", "clone_fuzzy_gains_residual", "clone_fuzzy_gains_wide")


def _clone_checks() -> list[Check]:
    seed_cells = r" \| ".join([", ".join([NUM] * 5) + rf", \*\*{NUM}\*\*"] * 5)
    checks = [Check(BASE, rf"\| `{name}` \| {seed_cells} \|",
                    lambda name=name: [v for seed in range(5) for v in clone_curve(name, seed)],
                    f"{name}'s nominal ITAE / floor per DAgger iteration") for name in CLONE_NAMES]
    checks += [Check(BASE, rf"\| `{name}` \| {NUM} \[{NUM}, {NUM}\] \|",
                     lambda name=name: [f(finals) for finals in [[clone_curve(name, s)[-1] for s in range(5)]]
                                        for f in (np.median, min, max)],
                     f"{name}'s final nominal ITAE / floor over seeds") for name in CLONE_NAMES]
    return checks


CHECKS: list[Check] = [
    # docs/benchmark.md
    Check(BENCH, rf"the\s+main experiment's tuned gain sets have Kd0 = {NUM}-{NUM} \(the interquartile range, up to{S}{NUM}\)",
          lambda: [*np.quantile(runs()[(runs()["track"] == "main") & (runs()["mode"] == "nominal")
                                       & (runs()["kind"] == "optimizer")]["gain_kd0"], [0.25, 0.75]),
                   runs()[(runs()["track"] == "main") & (runs()["kind"] == "optimizer")]["gain_kd0"].max()],
          "Kd0 of the tuned gain sets"),
    Check(BENCH, rf"median LMPSO run's gain set \(seed {NUM}, the run of Table 3\) costs {NUM}-{NUM} against {NUM}",
          lambda: [median_lmpso_gains()[0], *noisy_costs("lmpso"),
                   float(np.sort(column("lmpso"))[(len(column("lmpso")) - 1) // 2])],
          "the median LMPSO gain set with sensor noise"),
    Check(BENCH, rf"the MPC {NUM}-{NUM} against {NUM}\. A user who adds", lambda: [*noisy_costs("mpc"), single("mpc")],
          "the MPC with sensor noise"),
    Check(BENCH, rf"the best committed LMPSO gain set \(seed {NUM}\)",
          lambda: float(runs().iloc[column_index_of_best("lmpso")]["seed"]), "the best LMPSO run's seed"),
    *[Check(BENCH, rf"\| {mode} \| {NUM} \| {NUM} s \|", lambda mode=mode: floor_row(mode), f"the {mode} floors")
      for mode in ("nominal", "composite", "drift")],
    Check(BENCH, rf"K abs\(w\) \(1 - a\^\(d\+1\)\) = {NUM} degC", lambda: floor_of("disturbance")["peak_deviation"],
          "the sampled peak-deviation reference"),
    Check(BENCH, rf"A CMA-ES run with {NUM} evaluations reaches{S}a cost of {NUM} \(floor {NUM}\)",
          lambda: [column("cmaes", "budget", track="long").max(), column("cmaes", track="long").min(),
                   floor_of("nominal")["itae"]], "the best long CMA-ES run"),
    Check(BENCH, rf"its nominal cost is {NUM}, worse{S}than the plain SIMC PI \({NUM}\)",
          lambda: [single("empirical_fuzzy"), single("simc")], "DEFAULT_GAINS and SIMC, nominal cost"),
    *_box_checks(),
    # docs/leaderboard.md
    Check(BOARD, rf"The disturbance{S}mode's peak deviation of {NUM} degC is a \*\*reference\*\*",
          lambda: floor_of("disturbance")["peak_deviation"], "the peak-deviation reference"),
    Check(BOARD, rf"smallest{S}two-sided Mann-Whitney p is 2 / C\(35, 5\) = {NUM} \({NUM} against the robust track's 10\)",
          lambda: [2 / math.comb(35, 5), 2 / math.comb(15, 5)], "the smallest unpaired p of five runs"),
    Check(BOARD, rf"its committed size is about {NUM} MB",
          lambda: sum(f.stat().st_size for f in (ROOT / "results" / "ioh").rglob("*") if f.is_file()) / 1e6,
          "the archive's size"),
    Check(BOARD, rf"Paired, only 5 of{S}LMPSO's runs were used and the smallest two-sided Wilcoxon p was {NUM}",
          lambda: 2 / 2**5, "the smallest paired p of five pairs"),
    Check(BOARD, rf"no best-known search runs on the robust objective \(it{S}would cost {NUM} million episodes\)",
          lambda: 2 * 50_000 * 16 / 1e6, "the cost of best-known searches on the robust objective"),
    *[Check(BOARD, rf"\| {family} \| {words} \({NUM}\) \|", count, f"the {family} family's size") for family, words, count in (
        ("robust", "every robust-tuned optimiser against robust-tuned LMPSO, on the test mean",
         lambda: len(set(runs()[runs()["track"] == "robust"]["controller"])) - 1),
        ("robust, own", "every robust-tuned optimiser against its own nominal-tuned runs",
         lambda: len(set(runs()[runs()["track"] == "robust"]["controller"]))),
        ("robust RL", "every RL agent \\(largest budget\\) against robust-tuned LMPSO, on the test mean",
         lambda: len({c.split("@")[0] for c in runs()[runs()["kind"] == "rl"]["controller"]})),
        ("long", "every optimiser at 6 000 evaluations against LMPSO at 6 000, on the tuning objective's cost",
         lambda: len(set(runs()[runs()["track"] == "long"]["controller"])) - 1))],
    Check(BOARD, rf"against LMPSO, in each of the four modes \({NUM} x 4 = {NUM} with the default optimisers\)",
          lambda: [n_main() - 1, 4 * (n_main() - 1)], "the main family's size"),
    Check(BOARD, rf"every RL agent and budget against LMPSO, in each mode \({NUM} x 4 = {NUM}\)",
          lambda: [n_rl(), 4 * n_rl()], "the RL family's size"),
    Check(BOARD, rf"every DAgger clone \(`baselines/clone.py`\) against LMPSO, in each mode \({NUM} x 4 = {NUM}\)",
          lambda: [len(CLONE_NAMES), 4 * len(CLONE_NAMES)], "the clone family's size"),
    # docs/baselines.md
    *_clone_checks(),
    Check(BASE, rf"\| \*\*10\*\* \| \*\*{NUM}\*\* \| {NUM} \| {NUM} \|",
          lambda: [single("smith_predictor", "robust_train_mean"),
                   single("smith_predictor", "itae") / floor_of("nominal")["itae"], single("smith_predictor", "overshoot_pct")],
          "the chosen Smith predictor"),
    Check(BASE, rf"\*\*0\.97\*\* / 0\.98 / 0\.99 \| [\d ]+ / [\d ]+ / \*\*{NUM}\*\* / [\d ]+ / [\d ]+ \| {NUM} \| {NUM} \|",
          lambda: [single("mpc", "robust_train_mean"), single("mpc", "itae") / floor_of("nominal")["itae"],
                   single("mpc", "overshoot_pct")], "the chosen MPC"),
    Check(BASE, rf"the MPC comes within {NUM} % of the physical ITAE floor with {NUM} %{S}overshoot",
          lambda: [100 * (single("mpc", "itae") / floor_of("nominal")["itae"] - 1), single("mpc", "overshoot_pct")],
          "the MPC against the floor"),
    Check(BASE, rf"\| \+-50 % around the Cohen-Coon PID \(Kp {NUM}, Ki {NUM}, Kd {NUM}\)",
          lambda: [single("cohen_coon", "gain_kp0"), single("cohen_coon", "gain_ki0"), single("cohen_coon", "gain_kd0")],
          "the residual agents' base PID"),
    Check(BASE, rf"base controller \(phi = 0: the Cohen-Coon PID\) costs {NUM}, the untrained heater agent about {NUM}"
                rf"{S}million, SIMC's PI {NUM}\.",
          lambda: [single("cohen_coon"), untrained("ppo_heater") / 1e6, single("simc")], "the scale of the search"),
    Check(BASE, rf"\(the residual agent's stage-1 variant, {NUM} against{S}{NUM} with minibatches of 256",
          lambda: [search_row("ppo_gains_residual", 1, "learning_rate=0.0003,log_std_init=-2")[-1],
                   search_row("ppo_gains_residual", 2, "batch_size=256,learning_rate=0.001,log_std_init=-2")[-1]],
          "the residual agent's choice"),
    Check(BASE, rf"\(millions, against {NUM} for the MPC\)", lambda: single("mpc"), "the MPC's nominal cost"),
    Check(BASE, rf"The{S}wide SAC agent's {NUM}-{NUM} million are",
          lambda: sorted(v / 1e6 for v in rl_search()[rl_search()["agent"] == "sac_gains_wide"]["cost_600"]),
          "the wide SAC agent's search costs"),
    Check(BASE, rf"\(SAC's agents {NUM}-{NUM} env steps/s against {NUM} and {NUM}; medians over seeds",
          lambda: [min(steps_per_s(a) for a in ("sac_gains_residual", "sac_gains_wide", "sac_heater")),
                   max(steps_per_s(a) for a in ("sac_gains_residual", "sac_gains_wide", "sac_heater")),
                   steps_per_s("ppo_heater"), steps_per_s("ppo_gains_residual")], "the agents' training speed"),
    Check(BASE, rf"three{S}stages, {NUM} trainings in {NUM} minutes on the two cores",
          lambda: [len(rl_search()), rl_search()["train_seconds"].sum() / 60 / 2], "the search's cost"),
    Check(BASE, rf"the residual agents end {NUM} % to five times above",
          lambda: 100 * (rl_search()[rl_search()["agent"].str.endswith("gains_residual")]["cost_600"].min()
                         / single("cohen_coon") - 1), "the residual agents' best tuning run against their base"),
    *[Check(BASE, rf"\| `{rule}` \| [^|]+ \| {NUM} \| {NUM} \| {NUM} \|",
            lambda rule=rule: [single(rule, f"gain_{g}") for g in ("kp0", "ki0", "kd0")], f"the {rule} gains")
      for rule in ("ziegler_nichols", "cohen_coon", "simc", "amigo", "itae_setpoint")],
    Check(BASE, rf"checked on `ppo_heater` seed {NUM} at {NUM} episodes: nominal cost{S}{NUM} both ways",
          lambda: [0, 3000, float(runs()[(runs()["controller"] == "ppo_heater@3000") & (runs()["seed"] == 0)
                                         & (runs()["mode"] == "nominal") & (runs()["track"] == "main")]["cost"].iloc[0])],
          "a committed agent through evaluate_policy"),
    # docs/optimizers.md
    Check(OPT, rf"\| ipso \| {NUM} \| \[{NUM}, {NUM}\] \|", lambda: quartiles("ipso"), "IPSO's median [IQR]"),
    Check(OPT, rf"\| lmpso, mutation after 3 flat batches \(default\) \| {NUM} \| \[{NUM}, {NUM}\] \|",
          lambda: quartiles("lmpso"), "LMPSO's median [IQR]"),
    # results/leaderboard.md, a sentence the leaderboard writes, as an example of a p-value checked in context
    Check("results/leaderboard.md", rf"Kruskal-Wallis test across the pool fractions \(nominal cost, unpaired\): "
                                    rf"H = {NUM}, p = {NUM}\.", lambda: elite_kruskal(), "the elite-pool Kruskal-Wallis test"),
]


def _search_table_checks() -> list[Check]:
    checks = []
    for _, row in rl_search()[["agent", "stage", "variant"]].drop_duplicates().iterrows():
        agent, stage, variant = row["agent"], int(row["stage"]), row["variant"]
        n = len(rl_search()[(rl_search()["agent"] == agent) & (rl_search()["variant"] == variant)
                            & (rl_search()["stage"] == stage)])
        seeds = " / ".join([NUM] * n)
        checks.append(Check(BASE, rf"\| {agent} \| {stage} \| {re.escape(variant)} \| {seeds} \| (?:\*\*)?{NUM}",
                            lambda a=agent, s=stage, v=variant: search_row(a, s, v), f"RL search: {agent} {variant}"))
    return checks


CHECKS += _search_table_checks()


def steps_per_s(agent: str) -> float:
    """The median over seeds of ``agent``'s training speed (results/rl/<agent>/seed-*/training.json)."""
    import json

    return float(np.median([json.loads(f.read_text())["env_steps_per_s"]
                            for f in (ROOT / "results" / "rl" / agent).glob("seed-*/training.json")]))


def n_main() -> int:
    """The optimisers of the main experiment."""
    main = runs()[(runs()["track"] == "main") & (runs()["kind"] == "optimizer")]
    return len(set(main["controller"]))


def n_rl() -> int:
    """The RL agents and budgets (``agent@episodes``) of the main experiment."""
    return len(set(runs()[runs()["kind"] == "rl"]["controller"]))


def column_index_of_best(controller: str) -> int:
    table = runs()
    rows = table[(table["controller"] == controller) & (table["track"] == "main") & (table["mode"] == "nominal")]
    return int(table.index.get_loc(rows["cost"].idxmin()))


@functools.cache
def floor_of(mode: str) -> dict:
    from thermal_env import physical_floor

    return physical_floor(mode)


def floor_row(mode: str) -> list[float]:
    return [floor_of(mode)["itae"], floor_of(mode)["settling_time_s"]]


def untrained(agent: str) -> float:
    curves = pd.read_csv(ROOT / "results" / "rl_curves.csv")
    return float(np.median(curves[(curves["agent"] == agent) & (curves["episodes"] == 0)]["nominal_cost"]))


def elite_kruskal() -> list[float]:
    from scipy.stats import kruskal

    groups = [column("lmpso")] + [column(f"lmpso[elite={f}]", track="elite") for f in (0.05, 0.2, 0.3, 0.5)]
    result = kruskal(*groups)
    return [result.statistic, result.pvalue]


#: Numbers that are no statements in any doc: headings' section numbers, markdown table rules.
COMMON = [r"^#{1,6} [^\n]*"]
EXEMPT: list[Exempt] = [
    *[Exempt(path, pattern, "a heading") for path in DOCS for pattern in COMMON],
    # docs/benchmark.md
    Exempt(BENCH, section("ThermalFOPDT-v0 as implemented"), "the source's citation and the version name"),
    Exempt(BENCH, section("1. Plant"), "definition (SPEC's plant) and the tolerances of the tests that check it"),
    Exempt(BENCH, section("2. Modes"), "definition (SPEC's modes)"),
    Exempt(BENCH, section("The loop around the plant"), "definition; its one timing is dated (timed by hand on 2026-12-16)"),
    Exempt(BENCH, r"The robust track of the leaderboard.*?fill the kernel's lanes; timed by hand on 2026-12-15[^)]*\)\.",
           "the robust track's definition, a test tolerance, a dated timing"),
    Exempt(BENCH, section("Scenario families"), "definition of the families (the checked sentences are checks)"),
    Exempt(BENCH, section("3. Fuzzy inference F"),
           "definition; the table's accuracy and speed are a one-off analysis written on 2026-12-14 (no committed "
           "data holds it; the tests enforce the 1e-3 bound on 24 000 random inputs)"),
    Exempt(BENCH, section("4. Controller"), "definition (SPEC's law)"),
    Exempt(BENCH, section("The controller to take away"), "definition; the one timing is dated"),
    Exempt(BENCH, r"`benchmarks/bench_derivative_filter\.py` measures what it buys \(run on 2026-12-16\).*?"
                  r"longer filters add lag the gains were not tuned for\.",
           "the output of benchmarks/bench_derivative_filter.py, run on 2026-12-16"),
    Exempt(BENCH, section("A controller safe to deploy"), "the deployable controller's definition and an example"),
    Exempt(BENCH, section("Any controller"), "interface definition; the one timing is dated"),
    Exempt(BENCH, section("5. Metrics"), "definition"),
    Exempt(BENCH, r"\| mode \| ITAE floor .*?\| not in SPEC \|", "SPEC's continuous-time floors (the sampled ones are checks)"),
    Exempt(BENCH, section("6. Physical floors"), "definition; SPEC's continuous formula (4.424)"),
    Exempt(BENCH, r"Decision vector .*?Kud in \[0, 50\]", "SPEC's box"),
    Exempt(BENCH, r"SPEC's box was drawn .*?the tau/3 of the improved rule fixes that\.\)",
           "the scaled box's definition; the plain-SIMC trial is history, not committed data"),
    Exempt(BENCH, r"Measured with `[^`]*` \(10 seeds x 600 evaluations.*?not counted\):",
           "the script's set-up"),
    Exempt(BENCH, r"\| plant \| box \| runs at an edge", "a table header"),
    Exempt(BENCH, r"K 2, T 50 s\s+plant", "the plant's name"),
    Exempt(BENCH, r"\| (?:[a-z-]+: )?K [\d.]+, T \d+ s, tau [\d.]+ s \|", "a plant's definition"),
    Exempt(BENCH, r"in more than 1 of 10 runs|up to 9 of 10 in", "the number of seeds (10)"),
    Exempt(BENCH, r"^## Default gain set\n.*?(?=its nominal cost)", "DEFAULT_GAINS' definition"),
    Exempt(BENCH, section("The agent interface"), "the interface's definition; its timings are dated"),
    Exempt(BENCH, section("Process files"), "the file format's definition"),
    Exempt(BENCH, section("Identification from data"),
           "the method; its measurements are of tests/thermal_env/test_identify.py and benchmarks/bench_identify.py "
           "(2026-12-16)"),
    Exempt(BENCH, section("Dependencies"), "versions"),
    Exempt(BENCH, section("The closed loop as one boundary"), "the layout's definition"),
    Exempt(BENCH, section("The evaluator"), "the kernel's design; its timings are dated (benchmarks/bench_evaluate.py)"),
    Exempt(BENCH, section("On every core"), "the threading's design; its timings are dated (benchmarks/bench_evaluate.py)"),
    # docs/leaderboard.md
    Exempt(BOARD, section("What it runs"), "the job's definition (its defaults); its one timing is dated"),
    Exempt(BOARD, section("Robustness: the robust track and the margins"), "the track's definition"),
    Exempt(BOARD, section("Fixed-target and fixed-budget views"), "the views' definitions and a citation"),
    Exempt(BOARD, section("The open archive"), "the format's definition (problem ids, versions)"),
    Exempt(BOARD, section("What it writes"), "the files' description"),
    Exempt(BOARD, section("Paired or unpaired: the pairing rule"), "the rule (seeds and counts of its definition)"),
    Exempt(BOARD, section("The tests"), "the tests' definitions (levels, resamples, ROPE); its timings name "
           "benchmarks/bench_stats.py and the date; the count of comparisons is approximate"),
    Exempt(BOARD, r"^\| family \| comparisons.*?\| not yet written \|", "the families' definitions"),
    Exempt(BOARD, section("The families"), "the families' definitions: their sizes under the default plan"),
    Exempt(BOARD, section("A rerun served by the store"), "a dated measurement (benchmarks/bench_leaderboard.py --phases)"),
    Exempt(BOARD, section("The computed path"), "a dated reading of the store records' wall times"),
    Exempt(BOARD, section("The paper's claims"), "the paper's claimed numbers and the verdict rule's levels"),
    Exempt(BOARD, section("Resume, run key, failures and faults"), "exit codes, retry counts; one dated timing"),
    Exempt(BOARD, section("Parallel runs and Dask clusters"), "addresses of an example and default counts"),
    Exempt(BOARD, section("Scale"), "the output of benchmarks/bench_leaderboard.py, measured on 2026-12-15"),
    # docs/baselines.md
    Exempt(BASE, r"^Computed from the nominal plant.*?none of the five needs it\.", "the plant and the PID forms"),
    Exempt(BASE, r"\| `[a-z_]+` \| (?:Ziegler|Cohen|Skogestad|Astrom|ITAE)[^|]*\|", "the rules' sources and formulas"),
    Exempt(BASE, section("Why the heater agents fail: a diagnosis"),
           "the diagnosis runs (results/rl/diagnosis.csv): its table is checked whole against the script's "
           "--table by test_the_diagnosis_table_is_the_scripts; the prose quotes that table and the curves"),
    Exempt(BASE, r"\| `empirical_fuzzy` \|[^\n]*", "DEFAULT_GAINS (a definition, docs/benchmark.md)"),
    Exempt(BASE, r"^Two controllers that know.*?a test\)\.", "the references' definitions and their tests' tolerances"),
    Exempt(BASE, r"mean cost over the robust track's 16 training|its output of 2026-12-15 below",
           "the robust track's definition; the tuning's date"),
    Exempt(BASE, r"^\| Smith predictor tau_c s.*?\| 10, 0\.95 / 0\.97 \|[^\n]*",
           "the output of benchmarks/tune_references.py, run on 2026-12-15 (not committed; its chosen rows are checks)"),
    Exempt(BASE, r"the target: within 5 %, under 1 %.*?the chosen pole trades the two\.",
           "the target (a definition) and the reading of the tuning output above"),
    Exempt(BASE, section("RL agents").replace(r".*?(?=", r".*?(?=\| `ThermalFOPDTHeater|"),
           "the agents' envs (definitions)"),
    Exempt(BASE, r"\| [^|]*\| the heater command, \[-1, 1\] -> \[0, 200\] \|", "the heater action's definition"),
    Exempt(BASE, r"K = K_CC \(1 \+ 0\.5 phi\) \| \+-50 %", "the residual action's definition"),
    Exempt(BASE, r"\| [^|]*\| \(phi_p, phi_i, phi_d\): K = lower.*?one constant action away \|", "the wide action's definition"),
    Exempt(BASE, section("Evaluating your own agent"), "a recipe (its numbers are settings and a test's budget)"),
    Exempt(BASE, section("RL Zoo on the native vector env"),
           "the output of benchmarks/bench_zoo_train.py, two runs on 2026-12-16 (not committed), and its settings"),
    Exempt(BASE, r"^\(The gains agents replace.*?\(measured on 2026-12-15\)\.", "the previous agents (history, dated)"),
    Exempt(BASE, r"^- Hyperparameters in.*?\*\*seeds 0-4\*\*\.", "the recipes' files and seeds"),
    Exempt(BASE, r"^- Budgets in \*\*episodes\*\*.*?episodes\)\. PPO gets every budget; SAC gets 600", "the budgets"),
    Exempt(BASE, r"a heater step is 5 s, 50\s+samples, a gains step 1 s", "the interfaces' decision intervals"),
    Exempt(BASE, r"^- Training on the nominal plant.*?the most recent 30 s of commands\.", "training and evaluation set-up"),
    Exempt(BASE, r"^- The learning curve: .*?episodes; ", "the curve's definition"),
    Exempt(BASE, r"^Every variant trained for 600 episodes", "the search's budget"),
    Exempt(BASE, r"Stage 1: learning rate x initial log-std.*?minibatches of 500\.", "the search's stages"),
    Exempt(BASE, r"a variant within\s+5 % of the best goes to the cheaper one|stage-1 variant|minibatches of 256|"
                 r"\(phi = 0: ", "the selection rule and the variants' names"),
    Exempt(BASE, r"train three times slower", "a rounded factor of the table"),
    Exempt(BASE, r"\| [a-z_]+ \| \d \| [a-z_=0-9.,-]+ \|", "a search row's stage and variant (definitions)"),
    Exempt(BASE, r"\| agent \| stage \| variant \| nominal cost at 600 episodes", "a table header"),
    Exempt(BASE, r"at 600 episodes no variant of", "the search's budget"),
    Exempt(BASE, r"allows \(one per 25 env steps\)", "SAC's train frequency (hyperparams/sac.yml)"),
    Exempt(BASE, r"near -1 \(Kp and Ki near 0\), and the heater stays below 23\..*?on four seeds\)\.",
           "an inspection of the wide SAC agents' nominal actions (needs torch and the policies; in no committed table)"),
    Exempt(BASE, r"ranks them, n = 5 per agent", "the number of seeds"),
    Exempt(BASE, section("Cloned bounds (DAgger)"),
           "the protocol's settings (definitions: baselines.clone.CloneRecipe) and the expert's provenance; the modes "
           "table, the clip fractions and the times: the output of benchmarks/clone_bounds.py on the committed clones, "
           "run on 2026-12-16 (evaluating them needs torch; the wall times depend on the machine's load); its "
           "iteration table and nominal medians are checked above"),
    Exempt(BASE, r"and 3 000 episodes for its 15 trainings", "the long budget and SAC's trainings (3 agents x 5 seeds)"),
    # docs/optimizers.md
    Exempt(OPT, section("Optimisers"), "an example's budget and population"),
    Exempt(OPT, section("The interface"), "the interface's definition"),
    Exempt(OPT, section("The registry and plug-ins"), "the optimisers' settings and their sources (definitions)"),
    Exempt(OPT, section("Tested behaviour"),
           "the tests' thresholds (tests/optimizers), the Levy samplers' constants and a one-off comparison of the "
           "two samplers' quantiles (no committed data holds the draws)"),
    Exempt(OPT, r"reruns LMPSO on the benchmark objective \(30 seeds x 600 evaluations.*?\| optimiser \| median",
           "the ablation's set-up and date"),
    Exempt(OPT, r"\| lmpso, mutation after 3 flat", "the default setting (3), the row's label"),
    Exempt(OPT, r"\| lmpso, after \d+ (?:\(the mutation never fires\) )?\|[^\n]*",
           "the output of benchmarks/ablation_lmpso.py, rerun on 2026-12-16 with the same numbers (30 s of both "
           "cores: too slow for a test)"),
    Exempt(OPT, r"on our choice of 3\.", "the default setting"),
    Exempt(OPT, section("Speed"), "timings of benchmarks/bench_optimizers.py (2026-12-14) and of one NGOpt run "
           "(2026-12-16), dated in the text"),
    Exempt(OPT, section("Known issue"), "library versions and the budget at which nevergrad's choice changes"),
]


def test_every_check_holds() -> None:
    assert failures(CHECKS, ROOT) == []


@pytest.mark.parametrize("path", DOCS)
def test_every_number_is_checked_or_exempt(path: str) -> None:
    text = (ROOT / path).read_text(encoding="utf-8")
    assert uncovered(path, text, CHECKS, EXEMPT) == []


def test_swapped_medians_fail() -> None:
    text = (ROOT / OPT).read_text(encoding="utf-8")
    swapped = text.replace("| 170 869 |", "| @ |").replace("| 175 018 |", "| 170 869 |").replace("| @ |", "| 175 018 |")
    assert swapped != text
    broken = failures(CHECKS, ROOT, {OPT: swapped})
    assert any("IPSO's median" in f for f in broken) and any("LMPSO's median" in f for f in broken)


def test_a_wrong_p_value_fails() -> None:
    path = "results/leaderboard.md"
    text = (ROOT / path).read_text(encoding="utf-8")
    statistic, p = elite_kruskal()
    printed = re.search(r"across the pool fractions \(nominal cost, unpaired\): H = [\d.]+, p = ([\d.e-]+)\.", text)
    assert printed is not None and parse_number(printed.group(1))[0] == pytest.approx(p, abs=0.0005)
    wrong = text.replace(f"p = {printed.group(1)}.", "p = 0.03.")
    (check,) = [c for c in CHECKS if c.path == path]
    assert check_failures(check, text) == []
    assert any("printed 0.03" in f for f in check_failures(check, wrong))


def test_a_number_moved_to_another_sentence_fails() -> None:
    text = (ROOT / BENCH).read_text(encoding="utf-8")
    moved = text.replace("its nominal cost is 462 241", "its nominal cost is 265 033")
    assert any("DEFAULT_GAINS" in f for f in failures(CHECKS, ROOT, {BENCH: moved}))


def test_the_diagnosis_table_is_the_scripts() -> None:
    """docs/baselines.md's diagnosis table is what ``diagnose_rl.py --table`` prints from the committed CSV."""
    import subprocess
    import sys

    printed = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "diagnose_rl.py"), "--table",
                              "--csv", str(ROOT / "results" / "rl" / "diagnosis.csv")],
                             capture_output=True, text=True, check=True, cwd=ROOT).stdout.strip()
    assert printed.startswith("| stage | variant")
    assert printed in (ROOT / BASE).read_text(encoding="utf-8")
