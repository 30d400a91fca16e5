"""Regenerate optimizer_regression.json: seeded best values of every registered optimiser.

Run only after an intended change of an algorithm's behaviour, and say so in the commit:
``python tests/data/make_optimizer_regression.py``.
"""

import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

import optimizers  # noqa: E402
from tests.regression_cases import library_versions, regression_run  # noqa: E402

if __name__ == "__main__":
    record = {name: {"fun": regression_run(name), "versions": library_versions(name)} for name in optimizers.available()}
    path = Path(__file__).with_name("optimizer_regression.json")
    path.write_text(json.dumps(record, indent=2, sort_keys=True) + "\n")
    print(f"wrote {path}")
