"""Which runs a leaderboard consists of: the specs of every track, longest first."""

from __future__ import annotations

import optimizers
from baselines import available as baseline_names
from baselines.model_based import REFERENCES
from thermal_env import MODES

from .kinds import OBJECTIVES
from .kinds.baseline import BaselineKind
from .kinds.clone import CloneKind
from .kinds.optimizer import OptimizerKind
from .kinds.reference import ReferenceKind
from .kinds.rl import RLKind
from .records import RunSpec

__all__ = ["build_specs", "process_specs", "PROCESS_BASELINES", "BEST_KNOWN_SEARCHES", "BETAS", "SENSITIVITY_BETAS", "beta_label",
           "ELITE_FRACTIONS", "PAPER_ELITE_FRACTION", "elite_label"]

#: The Levy indices of the paper's sensitivity figure. Each runs LMPSO with exact stable steps
#: (``steps="stable"``): Mantegna's generator, LMPSO's default, gives no step at all at beta = 2.
SENSITIVITY_BETAS = (1.0, 1.5, 2.0)
#: The indices that need runs of their own (all three: the main LMPSO uses Mantegna's steps).
BETAS = SENSITIVITY_BETAS


def beta_label(beta: float) -> str:
    """The controller label of the sensitivity run of LMPSO with Levy index ``beta``."""
    return f"lmpso[stable,beta={beta}]"


#: LMPSO's elite pool (``elite_fraction``): the paper's 10 % against a pool of one (5 % of 20
#: particles: the single best, IPSO's guide) and larger pools. The paper's fraction is LMPSO's
#: default, so its runs are the main experiment's ``lmpso``; the others run in track ``elite``.
ELITE_FRACTIONS = (0.05, 0.1, 0.2, 0.3, 0.5)
PAPER_ELITE_FRACTION = 0.1


def elite_label(fraction: float) -> str:
    """The controller label of LMPSO with pool fraction ``fraction`` (the paper's: the main ``lmpso``)."""
    return "lmpso" if fraction == PAPER_ELITE_FRACTION else f"lmpso[elite={fraction}]"



#: The long searches of the best-known costs: (label, optimiser, options). IPOP-CMA-ES and DE
#: are the strongest general-purpose references registered; their minimum, and any lower cost a
#: leaderboard run finds, is the best-known cost of an objective (``tables.best_known``).
BEST_KNOWN_SEARCHES = (("best_known[cmaes_ipop]", "cmaes", (("restarts", "ipop"),)),
                       ("best_known[de]", "de", ()))


def build_specs(*, seeds: list[int], budget: int = 600, objective: str = "nominal", optimizer_names: list[str] | None = None,
                include_baselines: bool = True, include_rl: bool = True, rl_seeds: list[int] = (0, 1, 2, 3, 4),
                rl_tiny: bool = False, include_beta: bool = True, long_seeds: list[int] = (), long_budget: int = 0,
                best_known_budget: int = 0, robust_seeds: list[int] = (), include_references: bool = True,
                score_references: bool = True, include_elite: bool = True) -> list[RunSpec]:
    """Every run of a leaderboard, longest first (so that parallel workers finish together).

    The main experiment (every optimiser over ``seeds`` with ``budget`` evaluations), the LMPSO
    beta variants, the LMPSO pool fractions (:data:`ELITE_FRACTIONS`, with ``include_elite``), the
    baselines and the RL agents (each of ``baselines.rl.AGENTS`` over ``rl_seeds`` at each budget
    it is saved at; ``rl_tiny``: the few-second recipes of tests); with ``long_budget``, every optimiser again
    over ``long_seeds`` with that budget (the fixed-budget ranking at 10x the paper's budget);
    with ``best_known_budget``, the long searches of the best-known cost of ``objective`` and of
    every mode (:data:`BEST_KNOWN_SEARCHES`, seed 0); with ``robust_seeds``, every optimiser
    tuned on the robust track's training scenarios (``objective="robust"``); and the model-based
    references (Smith predictor, MPC), which have no seed.
    """
    if objective not in OBJECTIVES:
        raise ValueError(f"objective must be one of {OBJECTIVES}, got {objective!r}")
    names = optimizer_names or optimizers.available()
    unknown = [n for n in names if n not in optimizers.available()]
    if unknown:
        raise ValueError(f"unknown optimisers {unknown}; available: {optimizers.available()}")
    scored = bool(robust_seeds)  # the robust track scores every controller on its test set
    specs = []
    if include_references:
        # a reference's 216 robust-track episodes are Python-level (about 18 s each): --quick spares them
        specs += [RunSpec(ReferenceKind.name, name, name, robust_scores=scored and score_references) for name in REFERENCES]
    if best_known_budget:
        objectives = dict.fromkeys([objective, *MODES])
        specs += [RunSpec(OptimizerKind.name, name, label, 0, best_known_budget, target, options, track="best_known")
                  for target in objectives for label, name, options in BEST_KNOWN_SEARCHES]
    if long_budget:
        specs += [RunSpec(OptimizerKind.name, name, name, seed, long_budget, objective, track="long")
                  for seed in long_seeds for name in names]
    specs += [RunSpec(OptimizerKind.name, name, name, seed, budget, "robust", track="robust", robust_scores=True)
              for seed in robust_seeds for name in names]
    specs += [RunSpec(OptimizerKind.name, name, name, seed, budget, objective, robust_scores=scored)
              for name in names for seed in seeds]
    if include_beta and "lmpso" in names:
        specs += [RunSpec(OptimizerKind.name, "lmpso", beta_label(beta), seed, budget, objective,
                          (("beta", beta), ("steps", "stable")), track="beta")
                  for beta in BETAS for seed in seeds]
    if include_elite and "lmpso" in names:
        specs += [RunSpec(OptimizerKind.name, "lmpso", elite_label(fraction), seed, budget, objective,
                          (("elite_fraction", fraction),), track="elite")
                  for fraction in ELITE_FRACTIONS if fraction != PAPER_ELITE_FRACTION for seed in seeds]
    if include_baselines:
        specs += [RunSpec(BaselineKind.name, name, name, robust_scores=scored) for name in baseline_names()]
    if include_rl:
        specs += rl_specs(rl_seeds, rl_tiny, scored and not rl_tiny)  # tiny agents: a smoke run, 216 episodes each spared
        specs += clone_specs(rl_seeds, rl_tiny, scored and not rl_tiny)
    return specs


def rl_specs(seeds: list[int], tiny: bool = False, robust_scores: bool = False) -> list[RunSpec]:
    """One run per RL agent, training seed and saved budget; the largest budget is scored on the robust track."""
    from baselines import rl

    specs = []
    for agent in rl.AGENTS:
        recipe = rl.tiny(agent) if tiny else rl.recipe(agent)
        budgets = rl.snapshot_budgets(recipe)
        options = (("tiny", True),) if tiny else ()
        specs += [RunSpec(RLKind.name, agent, f"{agent}@{budget}", seed, budget, options=options,
                          robust_scores=robust_scores and budget == budgets[-1])
                  for seed in seeds for budget in budgets]
    return specs


def clone_specs(seeds: list[int], tiny: bool = False, robust_scores: bool = False) -> list[RunSpec]:
    """One run per DAgger clone of ``baselines.clone.CLONES`` and seed, labelled ``<clone>@<episodes>``
    (the expert-labelled episodes of its training); scored on the robust track with ``robust_scores``."""
    from baselines import clone

    specs = []
    for name in clone.CLONES:
        recipe = clone.tiny(name) if tiny else clone.recipe(name)
        episodes = recipe.lanes * recipe.iterations
        options = (("tiny", True),) if tiny else ()
        specs += [RunSpec(CloneKind.name, name, f"{name}@{episodes}", seed, episodes, options=options,
                          robust_scores=robust_scores) for seed in seeds]
    return specs


#: The tuning rules that apply to any FOPDT plant (the empirical fuzzy PID is the nominal plant's).
PROCESS_BASELINES = ("ziegler_nichols", "cohen_coon", "simc", "amigo", "itae_setpoint")


def process_specs(process: str, *, seeds: list[int], budget: int = 600, optimizer_names: list[str] | None = None,
                  include_baselines: bool = True, include_references: bool = True) -> list[RunSpec]:
    """The runs of a leaderboard on a user's process (``thermal-bench leaderboard --scenario FILE``).

    ``process`` is the process file's TOML text. Every optimiser over ``seeds`` with ``budget``
    evaluations, in the search box scaled to the process (``GainSet.bounds(scenario)``); the
    tuning rules of :data:`PROCESS_BASELINES` on its plant; the model-based references holding its
    plant as their model. One track, ``process``; no RL agents (they are trained on SPEC's modes).
    """
    names = optimizer_names or optimizers.available()
    unknown = [n for n in names if n not in optimizers.available()]
    if unknown:
        raise ValueError(f"--optimizers: unknown {unknown}; available: {optimizers.available()}")
    specs = [RunSpec(OptimizerKind.name, name, name, seed, budget, "process", track="process", process=process)
             for name in names for seed in seeds]
    if include_baselines:
        specs += [RunSpec(BaselineKind.name, name, name, objective="process", track="process", process=process)
                  for name in PROCESS_BASELINES]
    if include_references:
        specs += [RunSpec(ReferenceKind.name, name, name, objective="process", track="process", process=process)
                  for name in REFERENCES]
    return specs
