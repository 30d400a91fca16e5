"""Env steps/s of ``rl_zoo3.train`` on its default ``DummyVecEnv`` against ``baselines.zoo_train``'s native env.

    python benchmarks/bench_zoo_train.py [--algo ppo] [--env ThermalFOPDTHeater-v0] [--timesteps 20000]
        [--env-steps 20000] [--repeats 2]

Both run the zoo's own ``train`` on the same entry of ``hyperparams/<algo>.yml`` (its ``n_envs``,
``VecNormalize`` and hyperparameters), for a short budget, one torch thread, no evaluation. Two
figures each, best of the repeats, the two set-ups interleaved so that a noisy neighbour hits both
alike:

* training: the budget's env steps over the wall time of ``model.learn`` (env and updates);
* env only: steps of the training env the zoo built (with its monitor and ``VecNormalize``)
  under random actions, per second.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np
from rl_zoo3.exp_manager import ExperimentManager

from baselines.zoo_train import NativeExperimentManager, main

ROOT = Path(__file__).resolve().parents[1]


def timed(base: type[ExperimentManager], env_steps: int, out: dict) -> type[ExperimentManager]:
    """``base`` with ``learn`` timed and the training env then stepped ``env_steps`` times, into ``out``."""

    class Timed(base):
        def learn(self, model) -> None:
            start = time.perf_counter()
            super().learn(model)
            out["train_steps_per_s"] = model.num_timesteps / (time.perf_counter() - start)
            env = model.get_env()
            rng = np.random.default_rng(0)
            actions = rng.uniform(-1.0, 1.0, (env_steps // env.num_envs, env.num_envs, *env.action_space.shape))
            env.reset()
            start = time.perf_counter()
            for action in actions.astype(np.float32):
                env.step(action)
            out["env_steps_per_s"] = actions.shape[0] * env.num_envs / (time.perf_counter() - start)
            out["n_envs"] = env.num_envs

        def save_trained_model(self, model) -> None:  # the benchmark keeps nothing
            pass

    return Timed


def run(manager: type[ExperimentManager], args: argparse.Namespace) -> dict:
    out: dict = {}
    with tempfile.TemporaryDirectory() as log_folder:
        main(["--algo", args.algo, "--env", args.env, "--gym-packages", "baselines.zoo",
              "--conf-file", str(ROOT / "hyperparams" / f"{args.algo}.yml"), "-n", str(args.timesteps),
              "--eval-freq", "-1", "--log-folder", log_folder, "--seed", "0", "--verbose", "0"],
             timed(manager, args.env_steps, out))
    return out


def cli() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--algo", default="ppo", choices=["ppo", "sac"])
    parser.add_argument("--env", default="ThermalFOPDTHeater-v0")
    parser.add_argument("--timesteps", type=int, default=20_000, help="training budget, env steps")
    parser.add_argument("--env-steps", type=int, default=20_000, help="env-only steps after the training")
    parser.add_argument("--repeats", type=int, default=2)
    args = parser.parse_args()
    best = {name: {"train_steps_per_s": 0.0, "env_steps_per_s": 0.0} for name in ("dummy", "native")}
    managers = {"dummy": ExperimentManager, "native": NativeExperimentManager}
    for _ in range(args.repeats):
        for name, manager in managers.items():
            result = run(manager, args)
            n_envs = result.pop("n_envs")
            for key, value in result.items():
                best[name][key] = max(best[name][key], value)
    print(f"rl_zoo3.train --algo {args.algo} --env {args.env}, {args.timesteps} steps, {n_envs} envs, "
          f"best of {args.repeats}")
    print(f"{'vec env':<22}{'training steps/s':>18}{'env-only steps/s':>18}")
    for name, label in (("dummy", "DummyVecEnv (zoo)"), ("native", "SB3VecEnv (zoo_train)")):
        print(f"{label:<22}{best[name]['train_steps_per_s']:>18,.0f}{best[name]['env_steps_per_s']:>18,.0f}")
    for key in ("train_steps_per_s", "env_steps_per_s"):
        print(f"speed-up, {key.replace('_', ' ')}: {best['native'][key] / best['dummy'][key]:.1f}x")


if __name__ == "__main__":
    cli()
