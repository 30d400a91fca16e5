"""``thermal-bench``: the command line of thermal-fopdt-bench."""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import thermal_env
from thermal_env import GAIN_NAMES, MODES, GainSet


def _parse_gains(text: str | None) -> GainSet:
    if text is None:
        return thermal_env.DEFAULT_GAINS
    path = Path(text)
    if path.suffix == ".json" or path.is_file():
        if not path.is_file():
            raise ValueError(f"--gains: no such JSON file {text!r}")
        data = json.loads(path.read_text())
        if isinstance(data, dict) and "gains" in data:
            data = data["gains"]
        return GainSet(**data) if isinstance(data, dict) else GainSet.from_array(data)
    numbers = [part for part in text.replace(",", " ").split() if part]
    try:
        values = [float(part) for part in numbers]
    except ValueError:
        raise ValueError(f"--gains must be 8 numbers ({', '.join(GAIN_NAMES)}) or a JSON file, got {text!r}") from None
    if len(values) != 8:
        raise ValueError(f"--gains must be 8 numbers ({', '.join(GAIN_NAMES)}), got {len(values)}")
    return GainSet.from_array(values)


def _modes(mode: str) -> tuple[str, ...]:
    return MODES if mode == "all" else (mode,)


def _format_table(rows: dict[str, dict[str, float]]) -> str:
    modes = list(rows)
    names = list(dict.fromkeys(name for metrics in rows.values() for name in metrics))
    width = max(len(name) for name in names)
    lines = [f"{'metric':<{width}}  " + "  ".join(f"{m:>14}" for m in modes)]
    for name in names:
        cells = []
        for m in modes:
            value = rows[m].get(name)
            cells.append(f"{'-':>14}" if value is None else f"{value:>14.6g}")
        lines.append(f"{name:<{width}}  " + "  ".join(cells))
    return "\n".join(lines)


def _json_safe(value):
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)
    if isinstance(value, dict):
        return {k: _json_safe(v) for k, v in value.items()}
    return value


def cmd_evaluate(args: argparse.Namespace) -> int:
    gains = _parse_gains(args.gains)
    rows = {mode: thermal_env.evaluate(gains, mode) for mode in _modes(args.mode)}
    if args.json:
        print(json.dumps(_json_safe({"gains": gains.as_dict(), "metrics": rows}), indent=2))
    else:
        print("gains: " + ", ".join(f"{k}={v:.6g}" for k, v in gains.as_dict().items()))
        print(_format_table(rows))
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="thermal-bench", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    ev = sub.add_parser("evaluate", help="score a gain set in one or all modes")
    ev.add_argument("--gains", help=f"8 numbers ({' '.join(GAIN_NAMES)}) or a JSON file; default: DEFAULT_GAINS")
    ev.add_argument("--mode", default="all", choices=(*MODES, "all"), help="mode to evaluate (default: all)")
    ev.add_argument("--json", action="store_true", help="print JSON instead of a table")
    ev.set_defaults(func=cmd_evaluate)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except ValueError as err:
        parser.error(str(err))
    return 2


if __name__ == "__main__":
    sys.exit(main())
