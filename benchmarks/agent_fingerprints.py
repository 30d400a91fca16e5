"""The behaviour fingerprint of every RL agent's training env, for this checkout or another one.

Run: ``python benchmarks/agent_fingerprints.py [--source DIR]``. With ``--source``, the env
(``thermal_env``) and the agents' recipes (``baselines``) are imported from the checkout at
``DIR`` (say, a ``git worktree`` of the commit that trained the committed agents), while the
fingerprint itself is always this checkout's :func:`thermal_env.fingerprint.behaviour_fingerprint`:
equal lines on both sides show that the env behaves bit for bit as the one the agents were
trained on. Prints one line per agent.

``--rekey DIR`` (with ``--source``, the checkout that trained the agents in ``DIR``) then rewrites
each agent's ``config.json`` to this checkout's key, and only where nothing but the provenance
differs and the env's fingerprint at ``--source`` equals this checkout's: the saved policies are
left untouched. That is the one way to keep agents across a change of the training code that
cannot move them (a refactoring); anything else retrains.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent.parent


def _fingerprint_function():
    spec = importlib.util.spec_from_file_location("_fingerprint", HERE / "thermal_env" / "fingerprint.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.behaviour_fingerprint


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--source", type=Path, help="a checkout to import thermal_env and baselines from")
    parser.add_argument("--rekey", type=Path, help="an agent directory whose config.json files to rewrite (see above)")
    args = parser.parse_args()
    if args.rekey:
        if not args.source:
            parser.error("--rekey needs --source, the checkout that trained the agents")
        rekey(args.source, args.rekey)
        return
    if args.source:
        sys.path.insert(0, str(args.source.resolve()))
    fingerprint = _fingerprint_function()
    import thermal_env
    from baselines import rl

    print(f"# thermal_env from {Path(thermal_env.__file__).parent}")
    for name in rl.AGENTS:
        recipe = rl.recipe(name)
        env_kwargs = json.loads(json.dumps(recipe.env_kwargs()))  # the JSON-ready form config.json holds
        print(f"{name:<20} n_envs={recipe.n_envs:<3} {fingerprint(recipe.n_envs, env_kwargs)}")


def _fingerprints_at(source: Path) -> dict[str, str]:
    import subprocess

    lines = subprocess.run([sys.executable, __file__, "--source", str(source)], check=True, capture_output=True,
                           text=True).stdout.splitlines()
    return {line.split()[0]: line.split()[-1] for line in lines if not line.startswith("#")}


def rekey(source: Path, root: Path) -> None:
    """Rewrite the ``config.json`` of each agent under ``root`` whose env behaves as at ``source``."""
    from baselines import rl

    then = _fingerprints_at(source)
    for name in rl.AGENTS:
        for seed in rl.SEEDS:
            recipe = rl.recipe(name, seed)
            path = rl.agent_dir(recipe, root) / "config.json"
            saved, wanted = json.loads(path.read_text()), json.loads(json.dumps(recipe.as_dict()))
            same_recipe = all(saved.get(k) == v for k, v in wanted.items() if k != "provenance")
            same_env = then[name] == wanted["provenance"]["env_fingerprint"]
            if saved == wanted:
                print(f"{name} seed {seed}: key already current")
            elif same_recipe and same_env:
                path.write_text(json.dumps(recipe.as_dict(), indent=2, sort_keys=True) + "\n")
                print(f"{name} seed {seed}: config.json rewritten (fingerprint {then[name]} at {source} and here)")
            else:
                print(f"{name} seed {seed}: NOT rewritten (recipe same: {same_recipe}, env same: {same_env}); retrain it")


if __name__ == "__main__":
    main()
