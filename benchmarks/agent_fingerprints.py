"""The behaviour fingerprint of every RL agent's training env, for this checkout or another one.

Run: ``python benchmarks/agent_fingerprints.py [--source DIR]``. With ``--source``, the env
(``thermal_env``) and the agents' recipes (``baselines``) are imported from the checkout at
``DIR`` (say, a ``git worktree`` of the commit that trained the committed agents), while the
fingerprint itself is always this checkout's :func:`thermal_env.fingerprint.behaviour_fingerprint`:
equal lines on both sides show that the env behaves bit for bit as the one the agents were
trained on. Prints one line per agent; asserts nothing.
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
    args = parser.parse_args()
    if args.source:
        sys.path.insert(0, str(args.source.resolve()))
    fingerprint = _fingerprint_function()
    from baselines import rl

    import thermal_env

    print(f"# thermal_env from {Path(thermal_env.__file__).parent}")
    for name in rl.AGENTS:
        recipe = rl.recipe(name)
        env_kwargs = json.loads(json.dumps(recipe.env_kwargs()))  # the JSON-ready form config.json holds
        print(f"{name:<20} n_envs={recipe.n_envs:<3} {fingerprint(recipe.n_envs, env_kwargs)}")


if __name__ == "__main__":
    main()
