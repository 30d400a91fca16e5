"""The figure cache: a PNG is drawn again exactly when its key (code, libraries, inputs) or the
file itself changed, and only in an output directory with a run store."""

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from leaderboard import figure_cache, plots
from thermal_env import as_scenario


def _counting():
    calls = []

    def picture(values: dict, path: Path, title: str = "t") -> None:
        calls.append(title)
        Path(path).write_bytes(repr((sorted(values), title)).encode())

    picture.__module__ = plots.__name__  # keyed by the code of plots' import closure
    return figure_cache.cached(picture), calls


def test_drawn_once_then_when_an_input_or_the_file_changes(tmp_path):
    (tmp_path / "store").mkdir()
    draw, calls = _counting()
    path = tmp_path / "fig.png"
    values = {"a": np.arange(3.0)}
    draw(values, path)
    draw(values, path)
    assert calls == ["t"]
    assert (tmp_path / "store" / "figures" / "fig.png.json").is_file()
    draw({"a": np.arange(3.0) + 1e-12}, path)  # one bit of one input
    assert len(calls) == 2
    draw({"a": np.arange(3.0) + 1e-12}, path, title="u")  # a keyword argument
    assert len(calls) == 3
    path.write_bytes(b"edited by hand")
    draw({"a": np.arange(3.0) + 1e-12}, path, title="u")
    assert len(calls) == 4
    path.unlink()
    draw({"a": np.arange(3.0) + 1e-12}, path, title="u")
    assert len(calls) == 5 and path.is_file()
    (tmp_path / "store" / "figures" / "fig.png.json").write_text("{not json")
    draw({"a": np.arange(3.0) + 1e-12}, path, title="u")
    assert len(calls) == 6


def test_without_a_store_every_call_draws(tmp_path):
    draw, calls = _counting()
    draw({"a": 1.0}, tmp_path / "fig.png")
    draw({"a": 1.0}, tmp_path / "fig.png")
    assert len(calls) == 2 and not (tmp_path / "store").exists()


def test_an_argument_it_cannot_key_draws(tmp_path):
    (tmp_path / "store").mkdir()
    draw, calls = _counting()
    draw({"a": object()}, tmp_path / "fig.png")
    draw({"a": object()}, tmp_path / "fig.png")
    assert len(calls) == 2


def test_the_key_covers_values_types_and_order():
    key = lambda **arguments: figure_cache.figure_key(plots.beta_sensitivity, arguments)  # noqa: E731
    base = key(costs={"x": np.array([1.0, 2.0]), "y": np.array([3.0])})
    assert base == key(costs={"x": np.array([1.0, 2.0]), "y": np.array([3.0])})
    assert base != key(costs={"y": np.array([3.0]), "x": np.array([1.0, 2.0])})  # the legend's order
    assert base != key(costs={"x": np.array([1.0, 2.0], dtype=np.float32), "y": np.array([3.0])})
    assert key(v=0.0) != key(v=-0.0) and key(v=1) != key(v=1.0) and key(v="1") != key(v=1)
    assert key(v=[1, 2]) != key(v=(1, 2)) and key(v=[[1], 2]) != key(v=[1, [2]])
    series = pd.Series([1.0, 2.0], index=["a", "b"])
    assert key(v=series) != key(v=pd.Series([1.0, 2.0], index=["a", "c"]))
    assert key(v=as_scenario("nominal")) != key(v=as_scenario("composite"))
    assert key(v=pd.DataFrame({"a": [1.0]})) != key(v=pd.DataFrame({"b": [1.0]}))
    assert figure_cache.figure_key(plots.final_costs, {"v": 1}) != figure_cache.figure_key(plots.beta_sensitivity,
                                                                                             {"v": 1})


def test_a_real_figure_is_kept_byte_for_byte(tmp_path):
    (tmp_path / "store").mkdir()
    costs = {f"beta={b}": np.linspace(1e5, 2e5, 5) * b for b in (1.0, 1.5, 2.0)}
    path = tmp_path / "beta.png"
    plots.beta_sensitivity(costs, path)
    drawn = path.read_bytes()
    stamp = path.stat().st_mtime_ns
    plots.beta_sensitivity(costs, path)
    assert path.stat().st_mtime_ns == stamp  # skipped
    plots.beta_sensitivity({**costs, "beta=2.0": costs["beta=2.0"] * 1.1}, path)
    assert path.read_bytes() != drawn
    plots.beta_sensitivity(costs, tmp_path / "elsewhere.png")
    assert (tmp_path / "elsewhere.png").read_bytes() == drawn  # the cache never changes what is drawn


def test_cached_needs_a_path_parameter():
    with pytest.raises(ValueError, match="path"):
        figure_cache.cached(lambda values: None)


def test_a_store_it_cannot_write_only_loses_the_skip(tmp_path):
    (tmp_path / "store").mkdir()
    (tmp_path / "store" / "figures").write_text("a file where the directory would be")
    draw, calls = _counting()
    draw({"a": 1.0}, tmp_path / "fig.png")
    draw({"a": 1.0}, tmp_path / "fig.png")
    assert len(calls) == 2 and (tmp_path / "fig.png").is_file()
