"""Why the heater agents fail: PPO heater variants, one factor at a time, then combinations, on tuning seeds.

Every variant is the committed PPO heater recipe (``hyperparams/ppo.yml``, env
``ThermalFOPDTHeater-v0``) with one thing changed, trained on the tuning seeds 100 and 101 (never
the committed seeds 0-4) and scored as the committed agents are: the deterministic policy's
nominal cost (the benchmark's cost, whatever the training reward) over the physical ITAE floor,
at 600 episodes and, for the promising variants, 3 000, with the learning curve at
``rl.CURVE_EPISODES``. Stages:

1. one factor at a time: the training reward (``EnvConfig.reward="abs_error"``), the discount
   (gamma 0.99 and 0.95 against the recipe's 0.995: horizons of 100 and 20 decisions against a
   30 s dead time), the decision interval (2 s and 5 s; ``n_steps`` and ``batch_size`` scaled by
   1/interval so that an update still spans 200 s of every env in five minibatches), observation
   scaling (``norm_obs`` off; ``norm_reward`` off) and action scaling (``log_std_init`` -1 and -3
   against -2; the MPC's commands span 61-200 of [0, 200], full heat for 42 s, so the range
   cannot be narrowed).
2. combinations: every stage-1 factor that beat the recipe at 600 episodes (median over seeds)
   at its best level, all together, and with the shaped reward if it is not among them.
3. to 3 000 episodes: the best variant of stages 1-2 at 600 episodes, the recipe, the shaped
   reward and the second best, in that order (each with both seeds).
``sac``: the committed SAC heater recipe against ``gradient_steps=-1`` (one gradient step per
collected transition, SB3's ratio), seed 100, capped at ``--sac-episodes`` (default 200: about
17 minutes alone, against 2.6 for 600 episodes of the committed recipe).
``sac-best``: SAC (its committed recipe, the same gradient steps per episode) on the interface
(reward, decision interval) and discount of the best PPO variant, seed 100, 600 episodes.
``clone``: PPO started from a cloned policy (``--init-policy``: an SB3 ``ActorCriticPolicy``
``policy.pth``, with its ``vecnormalize.pkl`` beside it if it has one), skipped with a message
when there is none.

    python benchmarks/diagnose_rl.py --stage 1 --jobs 2      # then 2, 3, sac, clone
    python benchmarks/diagnose_rl.py --table                 # print the table only

Writes ``results/rl/diagnosis.csv`` as it goes, one row per training (``kind=training``) and per
curve point (``kind=curve``); a run skips the trainings it already holds, so an interrupted one
resumes. The trained agents go to ``--out`` (not committed).
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import multiprocessing
import sys
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))  # baselines, when run from a checkout

from baselines import rl  # noqa: E402
from thermal_env import EnvConfig  # noqa: E402

TUNING_SEEDS = (100, 101)
SHORT, LONG = 600, 3000
CSV_FIELDS = ("stage", "variant", "algo", "seed", "budget_episodes", "kind", "episodes", "cost", "cost_over_floor",
              "train_seconds", "env_steps", "env_steps_per_s")
#: stage 1: variant label -> changes to the recipe (keys: reward, interval_s, gamma, norm_obs, norm_reward,
#: log_std_init, gradient_steps, init_policy); "recipe" is the committed PPO heater recipe.
STAGE_1 = {
    "recipe": {},
    "reward=abs_error": {"reward": "abs_error"},
    "gamma=0.99": {"gamma": 0.99},
    "gamma=0.95": {"gamma": 0.95},
    "interval=2s": {"interval_s": 2.0},
    "interval=5s": {"interval_s": 5.0},
    "norm_obs=off": {"norm_obs": False},
    "norm_reward=off": {"norm_reward": False},
    "log_std_init=-1": {"log_std_init": -1.0},
    "log_std_init=-3": {"log_std_init": -3.0},
}
#: the factors of stage 1, each with the labels of its levels other than the recipe's
FACTORS = {"gamma": ("gamma=0.99", "gamma=0.95"), "interval": ("interval=2s", "interval=5s"),
           "norm_obs": ("norm_obs=off",), "norm_reward": ("norm_reward=off",),
           "log_std": ("log_std_init=-1", "log_std_init=-3")}


@dataclass(frozen=True)
class VariantRecipe(rl.AgentRecipe):
    """An :class:`rl.AgentRecipe` on an agent interface of its own instead of ``AGENT_ENVS[env_id]``.

    ``rl.train`` stops a training by its episode count (its callback), so another control
    interval trains the right number of episodes; its ``env_steps`` counts 1 000 steps per
    episode, whence this script's own count.
    """

    interface: EnvConfig | None = None

    @property
    def env_config(self) -> EnvConfig:
        return self.interface if self.interface is not None else super().env_config


def variant_recipe(changes: dict, seed: int, budget: int, algo: str = "ppo") -> VariantRecipe:
    """The committed heater recipe of ``algo`` with ``changes`` (see :data:`STAGE_1`)."""
    name = f"{algo}_heater"
    base = rl.read_hyperparams(algo, rl.AGENTS[name][1])
    overrides: dict = {}
    policy_kwargs = dict(base.get("policy_kwargs", {}))
    normalize = dict(base.get("normalize", {}))
    base_config = rl.recipe(name, seed, budget).env_config
    base_interval = float(base_config.control_interval_s)
    interval = float(changes.get("interval_s", base_interval))
    if interval != base_interval:
        k = interval / base_interval  # the runs of results/rl/diagnosis.csv: from the 1 s recipe of 2026-12-16
        if abs(k - round(k)) > 1e-9 and abs(1 / k - round(1 / k)) > 1e-9:
            raise ValueError(f"interval_s must be a whole multiple or fraction of the recipe's {base_interval:g} s, "
                             f"got {interval:g}")
        if algo == "ppo":  # an update keeps spanning 200 s of each env, in five minibatches
            overrides.update(n_steps=round(base["n_steps"] / k), batch_size=round(base["batch_size"] / k))
        else:  # SAC: learning starts after the same 10 episodes, with the same gradient steps per episode
            overrides.update(learning_starts=round(base["learning_starts"] / k),
                             gradient_steps=round(base["gradient_steps"] * k))
    for key in ("gamma", "gradient_steps"):
        if key in changes:
            overrides[key] = changes[key]
    if "log_std_init" in changes:
        policy_kwargs["log_std_init"] = changes["log_std_init"]
    for key in ("norm_obs", "norm_reward"):
        if key in changes:
            normalize[key] = changes[key]
    overrides.update(policy_kwargs=policy_kwargs, normalize=normalize)
    r = rl.recipe(name, seed, budget, overrides=overrides)
    config = dataclasses.replace(r.env_config, control_interval_s=interval, reward=changes.get("reward", base_config.reward))
    return VariantRecipe(**{f.name: getattr(r, f.name) for f in dataclasses.fields(rl.AgentRecipe)}, interface=config)


def _floor() -> float:
    from thermal_env.floors import physical_floor

    return physical_floor("nominal")["itae"]


#: PPO started from the cloned policy: the recipe as it is, then gentler fine-tuning (a 10x smaller
#: learning rate and exploration std, e^-4 = 0.018 of the action range), the value function trained
#: alone first (20 updates with the actor frozen: the clone has no critic), and the shaped reward.
CLONE_VARIANTS = {
    "init=clone": {},
    "init=clone+lr=1e-4+log_std=-4": {"clone_lr": 1e-4, "clone_log_std": -4.0},
    "init=clone+lr=1e-4+log_std=-4+critic_warmup=20": {"clone_lr": 1e-4, "clone_log_std": -4.0, "critic_warmup": 20},
    "init=clone+reward=abs_error+lr=1e-4+log_std=-4": {"reward": "abs_error", "clone_lr": 1e-4, "clone_log_std": -4.0},
}
_CLONE_KEYS = ("init_policy", "clone_lr", "clone_log_std", "critic_warmup")


def _fine_tuning(model, changes: dict, n_envs: int) -> int:
    """Apply the clone variants' options to ``model``; the value-only warm-up's updates (0: none)."""
    import torch

    if "clone_log_std" in changes:
        with torch.no_grad():
            model.policy.log_std.fill_(float(changes["clone_log_std"]))
    if "clone_lr" in changes:
        lr = float(changes["clone_lr"])
        model.learning_rate, model.lr_schedule = lr, (lambda _: lr)
    warmup = int(changes.get("critic_warmup", 0))
    if warmup:
        policy = model.policy
        actor = [policy.log_std, *policy.action_net.parameters(), *policy.mlp_extractor.policy_net.parameters()]
        for p in actor:  # Adam skips parameters without gradients: only the critic moves
            p.requires_grad_(False)
        model.learn(total_timesteps=warmup * n_envs * model.n_steps)
        for p in actor:
            p.requires_grad_(True)
    return warmup


def _train_with_init(r: VariantRecipe, root: Path, init_policy: str, changes: dict | None = None) -> dict:
    """``rl.train``'s training, started from the parameters of ``init_policy`` (the clone hook)."""
    import pickle
    import shutil

    import torch
    from stable_baselines3.common.policies import ActorCriticPolicy

    torch.set_num_threads(1)
    directory = rl.agent_dir(r, root)
    shutil.rmtree(directory, ignore_errors=True)
    directory.mkdir(parents=True)
    venv = rl._make_venv(r)
    model = rl._model(r, venv)
    source = ActorCriticPolicy.load(init_policy, device="cpu")
    model.policy.load_state_dict(source.state_dict())  # the same network: same names and shapes, or an error
    stats = Path(init_policy).with_name("vecnormalize.pkl")
    if stats.is_file() and hasattr(venv, "obs_rms"):
        with open(stats, "rb") as fh:
            venv.obs_rms = pickle.load(fh).obs_rms  # noqa: S301 (the clone's own file)
    warmup = _fine_tuning(model, changes or {}, r.n_envs)
    callback = rl._Snapshots(r, directory, False)
    start = time.perf_counter()
    model.learn(total_timesteps=r.budget_episodes * r.env_config.steps_per_episode + r.n_envs, callback=callback.sb3(),
                reset_num_timesteps=not warmup)
    return {"train_seconds": time.perf_counter() - start, "curve": callback.curve}


def _one(stage: str, label: str, changes: dict, seed: int, budget: int, algo: str, root: str) -> list[dict]:
    """Train one variant (in a fresh process) and return its CSV rows."""
    r = variant_recipe({k: v for k, v in changes.items() if k not in _CLONE_KEYS}, seed, budget, algo)
    out = Path(root) / f"{algo}-{label}"
    info = _train_with_init(r, out, changes["init_policy"], changes) if "init_policy" in changes else rl.train(r, out)
    floor = _floor()
    steps = budget * r.env_config.steps_per_episode  # the episodes' decisions, whatever the interval
    common = {"stage": stage, "variant": label, "algo": algo, "seed": seed, "budget_episodes": budget}
    rows = [{**common, "kind": "curve", "episodes": e, "cost": c, "cost_over_floor": c / floor} for e, c in info["curve"]]
    final = info["curve"][-1][1]
    rows.append({**common, "kind": "training", "episodes": budget, "cost": final, "cost_over_floor": final / floor,
                 "train_seconds": round(info["train_seconds"], 1), "env_steps": steps,
                 "env_steps_per_s": round(steps / info["train_seconds"])})
    return rows


def read_rows(path: Path) -> list[dict]:
    if not path.is_file():
        return []
    with path.open(newline="") as fh:
        return list(csv.DictReader(fh))


def _append(path: Path, rows: list[dict]) -> None:
    new = not path.is_file()
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("a", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=CSV_FIELDS)
        if new:
            writer.writeheader()
        writer.writerows(rows)


def cost_at(rows: list[dict], label: str, episodes: int, algo: str = "ppo") -> dict[int, float]:
    """seed -> cost / floor of variant ``label`` after ``episodes`` (from any training that reached it)."""
    out = {}
    for row in rows:
        if row["variant"] == label and row["algo"] == algo and row["kind"] == "curve" and int(row["episodes"]) == episodes:
            out[int(row["seed"])] = float(row["cost_over_floor"])
    return out


def _median(rows: list[dict], label: str, episodes: int = SHORT) -> float:
    costs = cost_at(rows, label, episodes)
    return float(np.median(list(costs.values()))) if len(costs) == len(TUNING_SEEDS) else np.inf


def _combinations(rows: list[dict]) -> dict[str, dict]:
    """Stage 2 (two trainings per seed at most, for time): the levels that beat the recipe at 600 episodes
    (median over seeds, the reward a factor too) all together, and, if the shaped reward is not among
    them, the shaped reward with the others."""
    base = _median(rows, "recipe")
    best = []
    for levels in {"reward": ("reward=abs_error",), **FACTORS}.values():
        level = min(levels, key=lambda label: _median(rows, label))
        if _median(rows, level) < base:
            best.append(level)
    others = [level for level in best if level != "reward=abs_error"]
    variants = {}
    if len(best) > 1:
        variants["+".join(best)] = _merge(best)
    if others and "reward=abs_error" not in best:
        variants["+".join(["reward=abs_error", *others])] = _merge(["reward=abs_error", *others])
    return variants


def _merge(labels: list[str]) -> dict:
    merged: dict = {}
    for label in labels:
        merged.update(STAGE_1[label] if label in STAGE_1 else _parse(label))
    return merged


def _parse(label: str) -> dict:
    return _merge(label.split("+")) if "+" in label else STAGE_1[label]


def _tasks(stage: str, rows: list[dict], args) -> list[tuple]:
    if stage == "1":
        return [("1", label, changes, seed, SHORT, "ppo") for label, changes in STAGE_1.items() for seed in TUNING_SEEDS]
    if stage == "2":
        return [("2", label, changes, seed, SHORT, "ppo") for label, changes in _combinations(rows).items()
                for seed in TUNING_SEEDS]
    if stage == "3":
        candidates = sorted({r["variant"] for r in rows if r["algo"] == "ppo" and r["stage"] in ("1", "2")},
                            key=lambda label: _median(rows, label))
        chosen = args.long or list(dict.fromkeys([*candidates[:1], "recipe", "reward=abs_error", *candidates[1:2]]))
        return [("3", label, _merge(label.split("+")), seed, LONG, "ppo") for label in chosen for seed in TUNING_SEEDS]
    if stage == "sac":
        return [("sac", "gradient_steps=-1", {"gradient_steps": -1}, 100, args.sac_episodes, "sac"),
                ("sac", "recipe", {}, 100, SHORT, "sac")]
    if stage == "sac-best":  # SAC on the best PPO variant's interface and discount
        best = min(sorted({r["variant"] for r in rows if r["algo"] == "ppo" and r["stage"] in ("1", "2")}),
                   key=lambda label: _median(rows, label))
        changes = {k: v for k, v in _merge(best.split("+")).items() if k in ("reward", "interval_s", "gamma")}
        label = "+".join(part for part in best.split("+") if part.split("=")[0] in ("reward", "interval", "gamma"))
        return [("sac", label, changes, 100, SHORT, "sac")] if changes else []
    if stage == "clone":
        if not args.init_policy or not Path(args.init_policy).is_file():
            print(f"no cloned policy at {args.init_policy!r}: the clone stage is skipped (give --init-policy PATH to "
                  f"an ActorCriticPolicy policy.pth of the heater agent's network)")
            return []
        path = str(Path(args.init_policy).resolve())
        return [("clone", label, {"init_policy": path, **extra}, seed, SHORT, "ppo")
                for label, extra in CLONE_VARIANTS.items() for seed in TUNING_SEEDS]
    raise ValueError(f"stage must be one of 1, 2, 3, sac, sac-best, clone; got {stage!r}")


def _done(rows: list[dict]) -> set[tuple]:
    return {(r["algo"], r["variant"], int(r["seed"]), int(r["budget_episodes"])) for r in rows if r["kind"] == "training"}


def run(stage: str, args) -> None:
    path = Path(args.csv)
    rows = read_rows(path)
    done = _done(rows)
    tasks = [t for t in _tasks(stage, rows, args) if (t[5], t[1], t[3], t[4]) not in done]
    print(f"stage {stage}: {len(tasks)} trainings to run", flush=True)
    start = time.perf_counter()
    context = multiprocessing.get_context("spawn")  # torch and the compiled kernel do not survive a fork
    pool = ProcessPoolExecutor(args.jobs, mp_context=context)
    try:
        futures = [pool.submit(_one, *task, args.out) for task in tasks]
        for future in as_completed(futures):
            new = future.result()
            _append(path, new)  # saved as it goes: a rerun skips it
            final = new[-1]
            print(f"  {final['algo']} {final['variant']} seed {final['seed']}: {final['cost_over_floor']:.1f}x the "
                  f"floor at {final['episodes']} episodes, {final['train_seconds']} s", flush=True)
    finally:  # on Ctrl-C too: the pending trainings are dropped, not waited for
        pool.shutdown(wait=False, cancel_futures=True)
    print(f"stage {stage}: {len(tasks)} trainings in {time.perf_counter() - start:.0f} s", flush=True)


def _lowest(rows: list[dict], label: str, algo: str) -> dict[int, float]:
    """seed -> the lowest cost / floor on the variant's curve (any checkpoint of its longest training)."""
    out: dict[int, float] = {}
    for r in rows:
        if r["variant"] == label and r["algo"] == algo and r["kind"] == "curve":
            seed = int(r["seed"])
            out[seed] = min(out.get(seed, np.inf), float(r["cost_over_floor"]))
    return out


def _cells(costs: dict[int, float]) -> list[str]:
    if not costs:
        return ["", ""]
    return [" / ".join(f"{costs[s]:.1f}" for s in sorted(costs)), f"{np.median(list(costs.values())):.1f}"]


def table(rows: list[dict]) -> str:
    """The Markdown table of every variant: cost / floor per tuning seed at 600 and 3 000 episodes, the
    lowest point of its curve, its training time."""
    lines = ["| stage | variant | cost / floor at 600 episodes (per seed) | median | at 3 000 | median | "
             "lowest on the curve | training s per seed (budget) |", "|---|---|---|---|---|---|---|---|"]
    seen: dict[tuple[str, str], str] = {}
    for r in rows:
        if r["kind"] == "training":
            seen.setdefault((r["algo"], r["variant"]), r["stage"])
    for (algo, label), stage in seen.items():
        cells = _cells(cost_at(rows, label, SHORT, algo)) + _cells(cost_at(rows, label, LONG, algo))
        lowest = _lowest(rows, label, algo)
        times = {(int(r["seed"]), int(r["budget_episodes"])): float(r["train_seconds"]) for r in rows
                 if r["kind"] == "training" and r["algo"] == algo and r["variant"] == label}
        spent = ", ".join(f"{t:.0f} ({b})" for (_, b), t in sorted(times.items()))
        name = label if algo == "ppo" else f"SAC {label}"
        for r in rows:  # a capped training: its cost at its own budget
            if (r["kind"] == "training" and r["algo"] == algo and r["variant"] == label
                    and int(r["budget_episodes"]) not in (SHORT, LONG)):
                name += f" (seed {r['seed']}, {float(r['cost_over_floor']):.1f} at {r['budget_episodes']} episodes)"
        lines.append(f"| {stage} | {name} | {' | '.join(cells)} | {' / '.join(f'{lowest[s]:.1f}' for s in sorted(lowest))}"
                     f" | {spent} |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--stage", choices=("1", "2", "3", "sac", "sac-best", "clone"), action="append",
                        help="stages to run, in order (repeatable); none: print the table")
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--out", default="/tmp/rl-diagnosis", help="where the trained variants are saved (not committed)")
    parser.add_argument("--csv", default=str(Path("results") / "rl" / "diagnosis.csv"))
    parser.add_argument("--sac-episodes", type=int, default=200,
                        help="the budget of the SAC gradient_steps=-1 run (a multiple of 50)")
    parser.add_argument("--init-policy", default=None, help="policy.pth of a cloned heater policy (the clone stage)")
    parser.add_argument("--long", nargs="+", metavar="VARIANT",
                        help="stage 3: these variants (labels of stages 1-2, in this order) instead of the automatic choice")
    parser.add_argument("--table", action="store_true", help="print the table of results/rl/diagnosis.csv")
    args = parser.parse_args(argv)
    if args.jobs < 1:
        parser.error(f"--jobs must be an integer >= 1, got {args.jobs}")
    if args.sac_episodes < 50 or args.sac_episodes % 50:
        parser.error(f"--sac-episodes must be a positive multiple of 50 (n_envs), got {args.sac_episodes}")
    try:
        for stage in args.stage or []:
            run(stage, args)
    except KeyboardInterrupt:
        print("interrupted: the finished trainings are in the CSV; run the same command again to resume")
        return 130
    print(table(read_rows(Path(args.csv))))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
