"""Bit-identity check of a speed-up: dump the numbers under one checkout, compare two dumps.

Run the dump once with the old code and once with the new, then compare::

    PYTHONPATH=/path/to/old python benchmarks/check_bits.py dump old.pkl [--part rl|ngopt|all]
    PYTHONPATH=/path/to/new python benchmarks/check_bits.py dump new.pkl [--part rl|ngopt|all]
    python benchmarks/check_bits.py compare old.pkl new.pkl

What is dumped (the leaderboard's calls, leaderboard/runner.py ``_rl_record`` and the optimiser runs):

* ``rl``: for every agent of ``baselines.rl.AGENTS`` and seed (the committed agents in
  ``--rl-dir``, their largest budget), the metrics dicts of the 216 robust-track episodes
  (``rl.evaluate_agent_many`` on the training set, then on the test set, as ``batch_scores``
  calls it), ``batch_scores``' result, ``rl.evaluate_agent`` in every mode and
  ``rl.agent_trajectory`` (every array) in the response modes.
* ``ngopt``: the leaderboard's ngopt runs (x, fun, nfev, nit, the whole history, info) at each
  of ``--ngopt-budgets`` evaluations on ``--ngopt-seeds``.

``compare`` checks floats by ``repr`` and arrays by ``tobytes`` and dtype: the same bits, not
close numbers. It prints every difference and exits 1 if there is one.
"""

from __future__ import annotations

import argparse
import pickle
import sys
import time
from pathlib import Path

import numpy as np


def dump_rl(rl_dir: Path, agents: list[str], seeds: list[int]) -> dict:
    import thermal_env
    from baselines import rl
    from leaderboard.robust import batch_scores, test_set, training_set

    out = {}
    for name in agents:
        for seed in seeds:
            recipe = rl.recipe(name, seed)
            budget = rl.snapshot_budgets(recipe)[-1]
            agent = rl.load(recipe, budget, rl_dir)
            start = time.perf_counter()
            many = {"train": rl.evaluate_agent_many(agent, training_set()),
                    "test": rl.evaluate_agent_many(agent, test_set())}
            seconds = time.perf_counter() - start
            scores = batch_scores(lambda scenarios, a=agent: [m["cost"] for m in rl.evaluate_agent_many(a, scenarios)])
            modes = {mode: rl.evaluate_agent(agent, mode) for mode in thermal_env.MODES}
            trajectories = {}
            for mode in ("nominal", "disturbance", "composite"):
                t = rl.agent_trajectory(agent, mode)
                trajectories[mode] = {"metrics": t.metrics, **{k: getattr(t, k) for k in ("t", "y", "u", "e", "kp", "ki", "kd")}}
            out[f"{name}@{budget}/seed-{seed}"] = {"many": many, "scores": scores, "modes": modes,
                                                   "trajectories": trajectories}
            print(f"{name}@{budget} seed {seed}: 216 episodes in {seconds:.2f} s", flush=True)
    return out


def dump_ngopt(budgets: list[int], seeds: list[int]) -> dict:
    import optimizers
    from leaderboard.runner import objective_function
    from thermal_env import GainSet

    out = {}
    for budget in budgets:
        for seed in seeds:
            start = time.perf_counter()  # the leaderboard's optimiser run (leaderboard/runner.py _perform)
            opt = optimizers.get("ngopt")(GainSet.bounds(), seed=seed)
            result = opt.minimize(objective_function("nominal", 1), budget)
            seconds = time.perf_counter() - start
            out[f"ngopt/{budget}/seed-{seed}"] = _as_plain(result)
            print(f"ngopt {budget} seed {seed}: {seconds:.2f} s", flush=True)
    return out


def _as_plain(result):
    """The fields of an optimiser's result, as plain values and arrays."""
    if isinstance(result, dict):
        return {k: _as_plain(v) for k, v in result.items()}
    fields = getattr(result, "__dataclass_fields__", None)
    if fields is not None:
        return {k: _as_plain(getattr(result, k)) for k in fields}
    return result


def compare(a, b, where: str = "") -> list[str]:
    """Every place where ``a`` and ``b`` differ in type, keys, length or bits."""
    if isinstance(a, dict) and isinstance(b, dict):
        if list(a) != list(b):
            return [f"{where}: keys {list(a)} != {list(b)}"]
        return [d for k in a for d in compare(a[k], b[k], f"{where}/{k}")]
    if isinstance(a, (list, tuple)) and isinstance(b, (list, tuple)):
        if type(a) is not type(b) or len(a) != len(b):
            return [f"{where}: {type(a).__name__}[{len(a)}] != {type(b).__name__}[{len(b)}]"]
        return [d for i, (x, y) in enumerate(zip(a, b, strict=True)) for d in compare(x, y, f"{where}[{i}]")]
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        a, b = np.asarray(a), np.asarray(b)
        same = a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes()
        return [] if same else [f"{where}: arrays differ ({a.dtype}{a.shape} vs {b.dtype}{b.shape})"]
    if type(a) is not type(b):
        return [f"{where}: {type(a).__name__} != {type(b).__name__}"]
    if isinstance(a, float):
        return [] if repr(a) == repr(b) else [f"{where}: {a!r} != {b!r}"]
    return [] if a == b else [f"{where}: {a!r} != {b!r}"]


def count_floats(value) -> int:
    if isinstance(value, dict):
        return sum(count_floats(v) for v in value.values())
    if isinstance(value, (list, tuple)):
        return sum(count_floats(v) for v in value)
    if isinstance(value, np.ndarray):
        return value.size
    return 1 if isinstance(value, float) else 0


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    d = sub.add_parser("dump")
    d.add_argument("path")
    d.add_argument("--part", choices=("rl", "ngopt", "all"), default="all")
    d.add_argument("--rl-dir", default=str(Path(__file__).resolve().parent.parent / "results" / "rl"))
    d.add_argument("--agents", nargs="*", default=None)
    d.add_argument("--seeds", nargs="*", type=int, default=[0, 1, 2, 3, 4])
    d.add_argument("--ngopt-budgets", nargs="*", type=int, default=[600, 6000])
    d.add_argument("--ngopt-seeds", nargs="*", type=int, default=[0, 1])
    c = sub.add_parser("compare")
    c.add_argument("old")
    c.add_argument("new")
    args = parser.parse_args(argv)
    if args.command == "dump":
        import thermal_env

        print(f"thermal_env from {thermal_env.__file__}", flush=True)
        data = {}
        if args.part in ("rl", "all"):
            from baselines import rl

            data["rl"] = dump_rl(Path(args.rl_dir), args.agents or list(rl.AGENTS), args.seeds)
        if args.part in ("ngopt", "all"):
            data["ngopt"] = dump_ngopt(args.ngopt_budgets, args.ngopt_seeds)
        Path(args.path).write_bytes(pickle.dumps(data))
        return 0
    old, new = (pickle.loads(Path(p).read_bytes()) for p in (args.old, args.new))
    differences = compare(old, new)
    for line in differences[:50]:
        print(line)
    print(f"{count_floats(old)} numbers compared: {len(differences)} differences"
          f" ({', '.join(f'{k}: {len(v)} runs' for k, v in old.items())})")
    return 1 if differences else 0


if __name__ == "__main__":
    sys.exit(main())
