"""Submissions: ``thermal-bench submit`` writes the folder, ``verify`` checks it, the leaderboard merges it.

One tiny submission of the worked example (the (1+1)-ES) for the module, with the plan of the
session's tiny leaderboard (``TINY`` and ``TINY_LONG``: 2 seeds of 40 evaluations, 2 long seeds of
80, 1 robust seed), so that the merge compares it with that leaderboard's LMPSO.
"""

import json
import shutil

import numpy as np
import pandas as pd
import pytest

import thermal_env
from leaderboard import stats, submissions
from leaderboard.cli import main
from leaderboard.kinds.submitted import load_optimizer
from leaderboard.records import RunRecord, RunSpec, spec_hash
from leaderboard.store import RunStore
from leaderboard.verify import choose_runs
from thermal_env import MODES

from .options import TINY, TINY_LONG

TARGET = "examples.submission_example.one_plus_one_es:OnePlusOneES"
NAME = "one_plus_one_es"
#: The session's tiny leaderboard's plan, as submit options.
TINY_PLAN = ["--seeds", "2", "--budget", "40", "--long-seeds", "2", "--long-budget", "80", "--robust-seeds", "1"]
#: That leaderboard's config (its header's), as the merge reads it.
TINY_CONFIG = {"seeds": 2, "budget": 40, "objective": "nominal", "long_seeds": 2, "long_budget": 80,
               "best_known_budget": 100, "robust_seeds": 1, "rl_seeds": 0}


@pytest.fixture(scope="module")
def submitted(tmp_path_factory):
    """The folder of submissions holding the tiny submission of the worked example."""
    root = tmp_path_factory.mktemp("submissions") / "subs"
    assert main(["submit", TARGET, "--out", str(root), *TINY_PLAN, "--jobs", "1", "--quiet"]) == 0
    return root


def _copy(submitted, tmp_path):
    root = tmp_path / "subs"
    shutil.copytree(submitted, root, ignore=shutil.ignore_patterns("store"))
    return root, root / NAME


def test_submit_writes_the_record_the_runs_and_their_histories(submitted):
    folder = submitted / NAME
    record = json.loads((folder / submissions.SUBMISSION_FILE).read_text())
    assert record["name"] == NAME and record["target"] == TARGET
    assert record["benchmark"] == "ThermalFOPDT-v0" and record["problem_revision"] == 1
    assert record["plan"]["main"] == {"seeds": [0, 1], "budget": 40, "objective": "nominal", "robust_scores": True}
    assert record["plan"]["long"]["budget"] == 80 and record["plan"]["robust"]["objective"] == "robust"
    assert len(record["evaluator"]["digest"]) == 12 and "thermal_env.kernel" in record["evaluator"]["modules"]
    assert list(record["code"]["modules"]) == ["examples.submission_example.one_plus_one_es"]
    assert {"numpy", "numba", "scipy"} <= set(record["libraries"]) and record["machine"]["machine"]
    runs = pd.read_csv(folder / submissions.RUNS_FILE)
    assert (runs["kind"] == "submitted").all() and (runs["controller"] == NAME).all()
    assert runs.drop_duplicates("config_hash")["track"].value_counts().to_dict() == {"main": 2, "long": 2, "robust": 1}
    assert len(runs) == 5 * len(MODES) and runs["cost"].notna().all()
    # the histories rebuilt from their improvements are the stored records' whole histories
    loaded = submissions.load_submission(folder)
    store = RunStore(folder / "store")
    for run in record["runs"]:
        stored: RunRecord = store.load(run["key"])
        assert np.array_equal(loaded.histories[run["config_hash"]], stored.history)
        assert spec_hash(stored.spec) == run["config_hash"]


def test_a_second_submit_is_served_by_the_store_and_rewrites_the_same_bytes(submitted, capsys):
    folder = submitted / NAME
    before = {p.name: p.read_bytes() for p in folder.iterdir() if p.is_file()}
    assert main(["submit", TARGET, "--out", str(submitted), *TINY_PLAN, "--jobs", "1", "--quiet"]) == 0
    assert "5 runs of one_plus_one_es (5 from the store)" in capsys.readouterr().out
    assert {p.name: p.read_bytes() for p in folder.iterdir() if p.is_file()} == before


def test_verify_reproduces_a_sample_to_the_bit(submitted, capsys):
    assert main(["verify", str(submitted / NAME), "--sample", "2", "--quiet"]) == 0
    out = capsys.readouterr().out
    assert "checked to the bit" in out and "all 2 reproduce" in out


@pytest.mark.slow
def test_verify_reproduces_every_run_to_the_bit(submitted, capsys):
    assert main(["verify", str(submitted / NAME), "--all", "--quiet"]) == 0
    out = capsys.readouterr().out
    assert "checked to the bit" in out and "all 5 reproduce" in out


def test_verify_fails_naming_the_run_whose_recorded_cost_was_tampered_with(submitted, tmp_path, capsys):
    _, folder = _copy(submitted, tmp_path)
    specs = submissions.load_submission(folder).specs()
    sampled = specs[choose_runs(specs, 1, seed=3)[0]]  # the run --sample 1 --seed 3 re-runs
    runs = submissions.read_exact_csv(folder / submissions.RUNS_FILE)
    row = runs.index[(runs["config_hash"] == spec_hash(sampled)) & (runs["mode"] == "drift")][0]
    runs.loc[row, "cost"] = np.nextafter(runs.loc[row, "cost"], np.inf)  # one bit
    runs.to_csv(folder / submissions.RUNS_FILE, index=False)
    assert main(["verify", str(folder), "--sample", "1", "--seed", "3", "--quiet"]) == 1
    err = capsys.readouterr().err
    assert "1 of 1 runs do not reproduce" in err
    assert (f"{sampled.track} track seed {sampled.seed} (config_hash {spec_hash(sampled)}): cost (drift) recorded "
            f"{float(runs.loc[row, 'cost'])!r}") in err


def test_verify_refuses_a_submission_whose_code_changed(submitted, tmp_path, capsys):
    _, folder = _copy(submitted, tmp_path)
    record = json.loads((folder / submissions.SUBMISSION_FILE).read_text())
    record["code"]["digest"] = "0" * 12
    (folder / submissions.SUBMISSION_FILE).write_text(json.dumps(record))
    assert main(["verify", str(folder), "--quiet"]) == 2
    assert "the submitted code here is not the recorded code" in capsys.readouterr().err


def test_the_sample_is_a_seeded_choice_without_replacement():
    specs = list(range(46))
    first = choose_runs(specs, 5, seed=0)
    assert first == choose_runs(specs, 5, seed=0) and len(set(first)) == 5 and first == sorted(first)
    assert choose_runs(specs, 5, seed=1) != first
    assert choose_runs(specs, 100) == specs and choose_runs(specs, None) == specs
    with pytest.raises(ValueError, match="--sample must be an integer >= 1"):
        choose_runs(specs, 0)


def test_the_merge_compares_with_lmpso_unpaired_in_a_family_of_its_own(submitted, tiny_leaderboard):
    every_run = pd.read_csv(tiny_leaderboard / "runs.csv")
    merged = submissions.merge(submitted, every_run, TINY_CONFIG)
    assert not merged.refused
    table = merged.table
    assert list(zip(table["track"], table["mode"], strict=True)) == [
        *(("main", m) for m in MODES), ("long", "nominal"), ("robust", "test mean")]
    assert (table["test"] == "mannwhitney").all() and (table["n_pairs"] == 0).all()
    assert table["n"].tolist() == [2, 2, 2, 2, 2, 1] and table["n_ref"].iloc[:5].eq(2).all()
    lmpso = every_run[(every_run["controller"] == "lmpso") & (every_run["track"] == "main")]
    ours = pd.read_csv(submitted / NAME / "runs.csv")
    for mode in MODES:
        expected = stats.unpaired_comparison(ours[(ours["track"] == "main") & (ours["mode"] == mode)]["cost"],
                                             lmpso[lmpso["mode"] == mode]["cost"])
        assert table.set_index(["track", "mode"]).loc[("main", mode), "p_vs_ref"] == expected.p_value
    holm = stats.holm(dict(enumerate(table["p_vs_ref"])))
    assert np.allclose(table["p_vs_ref_holm"], [holm[i] for i in range(len(table))], equal_nan=True)


@pytest.mark.parametrize(("edit", "reason"), [
    (lambda r: r.update(benchmark="ThermalFOPDT-v1"), "made under benchmark 'ThermalFOPDT-v1', this benchmark is"),
    (lambda r: r.update(problem_revision=0), "made under problem revision 0"),
    (lambda r: r["evaluator"].update(digest="0" * 12), "made with other evaluation code (evaluator digest 000000000000"),
    (lambda r: r["plan"]["main"].update(budget=600),
     "made with 2 main-track seeds of 600 evaluations, this leaderboard's are 2 of 40"),
    (lambda r: r["plan"]["long"].update(seeds=[0]), "made with 1 long-track seeds of 80 evaluations"),
    (lambda r: r["plan"].pop("robust"), "it has no robust-track runs, this leaderboard has 1 seeds of 40 evaluations"),
])
def test_the_merge_refuses_another_benchmark_version_evaluator_or_plan(submitted, tmp_path, tiny_leaderboard, edit,
                                                                         reason, capsys):
    root, folder = _copy(submitted, tmp_path)
    record = json.loads((folder / submissions.SUBMISSION_FILE).read_text())
    edit(record)
    (folder / submissions.SUBMISSION_FILE).write_text(json.dumps(record))
    merged = submissions.merge(root, pd.read_csv(tiny_leaderboard / "runs.csv"), TINY_CONFIG)
    assert merged.table.empty and merged.refused[0][0] == NAME and reason in merged.refused[0][1]
    assert f"submission {NAME} refused: " in capsys.readouterr().err
    assert any(reason in line for line in submissions.section(merged))


@pytest.mark.parametrize("damage", ["record", "runs"])
def test_a_damaged_folder_is_refused_and_the_others_merged(submitted, tmp_path, tiny_leaderboard, damage, capsys):
    root, folder = _copy(submitted, tmp_path)
    shutil.copytree(folder, root / "broken")
    if damage == "record":
        record = json.loads((root / "broken" / submissions.SUBMISSION_FILE).read_text())
        record.update(name="broken", runs=[{"no": "spec"}])
        (root / "broken" / submissions.SUBMISSION_FILE).write_text(json.dumps(record))
    else:
        (root / "broken" / submissions.RUNS_FILE).write_text("a,b\n1,2\n")
    merged = submissions.merge(root, pd.read_csv(tiny_leaderboard / "runs.csv"), TINY_CONFIG)
    assert set(merged.table["submission"]) == {NAME}
    assert [name for name, _ in merged.refused] == ["broken"]
    assert "submission broken refused: " in capsys.readouterr().err


@pytest.mark.slow
def test_the_leaderboard_merges_a_submission_and_refuses_another_writing_everything_else(submitted, tmp_path,
                                                                                          tiny_leaderboard, capsys):
    root, _ = _copy(submitted, tmp_path)
    stale = root / "stale"  # the same runs, as if made under the next benchmark version
    shutil.copytree(root / NAME, stale)
    record = json.loads((stale / submissions.SUBMISSION_FILE).read_text())
    record.update(name="stale", benchmark="ThermalFOPDT-v1")
    (stale / submissions.SUBMISSION_FILE).write_text(json.dumps(record))
    out = tmp_path / "lb"
    shutil.copytree(tiny_leaderboard / "store", out / "store")  # every run served by the store
    args = ["leaderboard", "--out", str(out), *TINY, *TINY_LONG, "--no-rl", "--jobs", "1", "--submissions", str(root)]
    assert main(args) == 0
    assert "submission stale refused: made under benchmark 'ThermalFOPDT-v1'" in capsys.readouterr().err
    md = (out / "leaderboard.md").read_text()
    assert "## Submissions" in md and f"| {NAME} | main | nominal | 2 |" in md and "- Refused: `stale`" in md
    merged = pd.read_csv(out / "submissions.csv")
    assert set(merged["submission"]) == {NAME} and len(merged) == len(MODES) + 2
    for name in ("runs.csv", "leaderboard.csv", "robust.csv"):  # no committed number moves
        assert (out / name).read_bytes() == (tiny_leaderboard / name).read_bytes(), name
    if (out / "index.html").is_file():
        page = (out / "index.html").read_text()
        assert 'id="t-submissions"' in page and "Refused: <code>stale</code>" in page


@pytest.mark.parametrize(("target", "message"), [
    ("no_such_module_xyz:Es", "cannot import module 'no_such_module_xyz'"),
    ("optimizers.base:Nope", "module 'optimizers.base' has no attribute 'Nope'"),
    ("json:JSONDecoder", "'json:JSONDecoder' is not a subclass of optimizers.Optimizer"),
    ("json:", "'json:' is not MODULE:CLASS"),
    ("no-such-plug-in", "'no-such-plug-in' is neither MODULE:CLASS"),
    ("optimizers.base:Optimizer", "keeps optimizers.Optimizer's name 'base'"),
    ("optimizers.lmpso:LMPSO", "'lmpso' is a built-in optimiser's name"),
])
def test_a_bad_target_is_a_clear_error(target, message, tmp_path, capsys):
    assert main(["submit", target, "--out", str(tmp_path), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("thermal-bench submit: error: ") and message in err
    assert not any(tmp_path.iterdir())


def test_an_installed_plug_in_is_submitted_by_its_name(monkeypatch):
    import optimizers

    cls = load_optimizer(TARGET)
    monkeypatch.setitem(optimizers.registry._REGISTERED, "es_plug_in", cls)
    assert load_optimizer("es_plug_in") is cls
    assert submissions.submission_name(cls) == NAME


def test_an_unsafe_name_is_refused():
    cls = load_optimizer(TARGET)
    for bad in ("../x", "a/b", "", ".hidden", "x" * 65):
        with pytest.raises(ValueError, match="must be a folder name"):
            submissions.submission_name(type("Bad", (cls,), {"name": bad}))


@pytest.mark.parametrize("spec", [
    RunSpec("submitted", TARGET, NAME, 0, 40, robust_scores=True),
    RunSpec("submitted", TARGET, NAME, 0, 40, objective="robust", track="robust", robust_scores=True),
], ids=lambda spec: spec.track)
def test_the_evaluator_digest_covers_every_benchmark_module_a_submitted_run_executes(spec, monkeypatch):
    from leaderboard import keys, robust, runner

    from .test_keys import _allowed_files, _traced_files

    _, modules = submissions.evaluator_digest([spec])
    assert set(modules) == set(keys.executed_modules(spec)) - {TARGET.split(":")[0]}
    small = tuple(thermal_env.scenario_family("perturbed", 2, 5))
    monkeypatch.setattr(robust, "training_set", lambda: small[:1])
    monkeypatch.setattr(robust, "test_set", lambda: small)
    context, kind = runner.context_for(), spec.run_kind
    kind.perform(spec, context)  # compiled and imported before the trace
    executed = _traced_files(lambda: kind.perform(spec, context))
    assert executed and executed <= _allowed_files(spec), sorted(map(str, executed - _allowed_files(spec)))
