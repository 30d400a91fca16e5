"""``--dry-run``: which runs the store would serve, which it would compute, and why."""

from __future__ import annotations

import json
from collections import Counter
from pathlib import Path

from .keys import explain, provenance
from .records import RunRecord, spec_hash
from .runner import context_for

__all__ = ["plan_rows", "print_plan"]


def _stored_by_spec(directory: Path) -> dict[str, list[RunRecord]]:
    """Every readable record under ``directory``, by spec hash; nothing is moved or written."""
    found: dict[str, list[RunRecord]] = {}
    for path in sorted(Path(directory).glob("*.json")) if Path(directory).is_dir() else ():
        try:
            record = RunRecord.from_json(json.loads(path.read_text()))
        except (OSError, ValueError):
            continue
        found.setdefault(spec_hash(record.spec), []).append(record)
    return found


def plan_rows(specs, store_dir: Path, rl_dir: Path) -> list[tuple[object, str, str]]:
    """``(spec, action, reason)`` per spec: action ``reuse``, ``compute`` or ``recompute``
    (with ``train`` when its kind must first train what it evaluates)."""
    stored = _stored_by_spec(store_dir)
    context = context_for(rl_dir)
    rows = []
    for spec in specs:
        key = spec.key()
        candidates = stored.get(spec_hash(spec), [])
        same = [r for r in candidates if r.key == key]
        if any(r.ok for r in same):
            rows.append((spec, "reuse", ""))
            continue
        training = " (trains first)" if spec.run_kind.announce(spec, context) else ""
        if same:
            rows.append((spec, "recompute" + training, "its stored run failed"))
        elif candidates:
            latest = max(candidates, key=lambda r: r.ok)  # a successful one says more
            reason = explain(latest.provenance, provenance(spec)) if latest.provenance else "stored by an older format"
            rows.append((spec, "recompute" + training, reason or "its key changed"))
        else:
            rows.append((spec, "compute" + training, "not in the store"))
    return rows


def print_plan(specs, store_dir: Path, rl_dir: Path, shown: int = 4) -> None:
    """Print the counts, then each reason with the runs it concerns."""
    rows = plan_rows(specs, store_dir, rl_dir)
    actions = Counter(action.split(" ")[0] for _, action, _ in rows)
    print(f"{len(rows)} runs: {actions['reuse']} from the store, {actions['compute']} to compute, "
          f"{actions['recompute']} to recompute (store: {store_dir})")
    groups: dict[tuple[str, str], list[str]] = {}
    for spec, action, reason in rows:
        if action != "reuse":
            groups.setdefault((action, reason), []).append(spec.run_kind.describe(spec))
    for (action, reason), names in sorted(groups.items(), key=lambda item: -len(item[1])):
        more = f", ... ({len(names) - shown} more)" if len(names) > shown else ""
        print(f"  {action} {len(names)}: {reason}: {', '.join(names[:shown])}{more}")
