"""The install is self-contained: packaged paper numbers, configs, docs; ``init``, ``reproduce``.

Oracles: the packaged reference values equal the shared transcription (when it is there);
``init`` writes the packaged bytes; a report built from a folder outside the checkout, with
no override, shows the paper's printed numbers in Tables 1-2.
"""

from __future__ import annotations

import csv
import re
from pathlib import Path

import pytest
import yaml
from conftest import REPO, write_experiment

from scararepro import packaged
from scararepro.cli.reproduce import init_files
from scararepro.report import build as report
from scararepro.report.reference import ENV_VAR, load_reference, packaged_path

SHARED_REFERENCE = REPO.parent / "shared" / "paper" / "reference-values.yaml"
SHORT = {"timing": {"T": 1.0, "Ts": 0.002}, "plant": {"payload": {"mass": 1.0}}}


def test_packaged_reference_equals_the_shared_transcription():
    if not SHARED_REFERENCE.is_file():
        pytest.skip(f"{SHARED_REFERENCE} absent (a clone with nothing beside it)")
    shared = yaml.safe_load(SHARED_REFERENCE.read_text(encoding="utf-8"))
    assert yaml.safe_load(packaged_path().read_text(encoding="utf-8")) == shared


def test_the_package_never_reads_the_shared_folder():
    for src in (REPO / "scararepro").rglob("*.py"):
        assert "shared/paper" not in src.read_text(encoding="utf-8"), src


def test_checkout_configs_and_docs_are_the_packaged_files():
    """One copy: top-level configs/ and docs/ are links to scararepro/data."""
    for folder in ("configs", "docs"):
        assert (REPO / folder).resolve() == (REPO / "scararepro" / "data" / folder).resolve()
    assert "configs/paper/exp1-controllers.yaml" in init_files()
    assert "docs/model.md" in init_files()


def test_init_writes_the_packaged_files_and_refuses_to_overwrite(cli, tmp_path):
    dest = tmp_path / "w"
    res = cli("init", dest)
    assert res.exit_code == 0, res.stderr
    for rel in init_files():
        assert (dest / rel).read_bytes() == packaged.packaged(rel).read_bytes(), rel
    mine = dest / "configs" / "paper" / "exp1-controllers.yaml"
    mine.write_text("experiment: mine\n", encoding="utf-8")
    res = cli("init", dest)
    assert res.exit_code == 2 and res.stderr.startswith("error: ")
    assert res.stderr.count("\n") == 1 and "--force" in res.stderr
    assert mine.read_text(encoding="utf-8") == "experiment: mine\n"
    assert cli("init", dest, "--force").exit_code == 0
    assert mine.read_bytes() == packaged.packaged(f"configs/paper/{mine.name}").read_bytes()


def test_init_into_a_file_is_one_line(cli, tmp_path):
    (tmp_path / "f").write_text("x")
    res = cli("init", tmp_path / "f")
    assert res.exit_code == 2 and res.stderr.startswith("error: ")
    assert res.stderr.count("\n") == 1 and "Traceback" not in res.stderr


def test_hardware_vs_sim_runs_from_an_init_folder(cli, tmp_path, monkeypatch):
    cli("init", tmp_path / "w")
    monkeypatch.chdir(tmp_path)
    res = cli("run", "w/configs/examples/hardware-vs-sim.yaml", "--out", "w/runs")
    assert res.exit_code == 0, res.stderr
    assert (tmp_path / "w/runs/hardware-vs-sim/logged/metrics.json").is_file()


def _paper_runs(tmp: Path) -> Path:
    """Short (T = 1 s) runs of both paper experiments, with the paper's trial names."""
    from scararepro.config import load_experiment
    from scararepro.results.runner import run_experiment

    out = tmp / "runs"
    for spec in report.PAPER_EXPERIMENTS:
        ref_rows = load_reference()[spec.table]
        kind = "saturation" if spec.table == "table2" else "controller"
        names = {"nonadaptive_smc": "smc", "grnn_smc": "grnn", "mlp_smc": "mlp"}
        trials = [{"name": r, kind: {"kind": names.get(r, r)}} for r in ref_rows]
        fixed = {"controller": {"kind": "grnn"}} if kind == "saturation" else {}
        cfg = write_experiment(tmp / f"{spec.name}.yaml", trials, {**SHORT, **fixed}, spec.name)
        run_experiment(load_experiment(cfg), out)
    return out


def test_report_outside_the_checkout_shows_the_paper_numbers(tmp_path, monkeypatch):
    monkeypatch.delenv(ENV_VAR, raising=False)
    monkeypatch.chdir(tmp_path)  # nothing of the checkout (or ../shared) is near
    runs = _paper_runs(tmp_path)
    index = report.build_report(runs, tmp_path / "reports", pdf=False)
    html = index.read_text(encoding="utf-8")
    ref = load_reference()
    for table in ("table1", "table2"):
        rows = {
            r["trial"]: r for r in csv.DictReader((index.parent / "tables" / f"{table}.csv").open())
        }
        for row, vals in ref[table].items():
            assert float(rows[row]["paper_IAE"]) == vals["IAE"]
            assert float(rows[row]["paper_ITAE"]) == vals["ITAE"]
            assert report.fmt_num(vals["IAE"], report.PAPER_DIGITS) in html
    # the docs link points at the copy written beside index.html
    assert 'href="docs/model.md"' in html
    assert (index.parent / "docs" / "model.md").read_text(encoding="utf-8") == (
        packaged.doc_text("model.md")
    )
    assert "could not be read" not in html


def test_a_missing_results_folder_is_named_before_the_reference(cli, tmp_path, monkeypatch):
    monkeypatch.setenv(ENV_VAR, str(tmp_path / "absent.yaml"))
    res = cli("report", tmp_path / "nope", "-o", tmp_path / "out")
    assert res.exit_code == 2 and "no such results folder" in res.stderr


def test_reproduce_without_configs_is_one_line(cli, tmp_path):
    res = cli("reproduce", tmp_path)
    assert res.exit_code == 2 and res.stderr.count("\n") == 1
    assert "scararepro init" in res.stderr


def test_reproduce_runs_experiments_studies_report_and_check(cli, tmp_path):
    """A small folder shaped like ``init``'s: both experiments, one study, report, check."""
    root = tmp_path / "w"
    (root / "configs" / "paper").mkdir(parents=True)
    (root / "configs" / "studies").mkdir()
    runs = _paper_runs(tmp_path)
    for spec in report.PAPER_EXPERIMENTS:
        (tmp_path / f"{spec.name}.yaml").rename(root / spec.config)
    study = {
        "base": "../paper/exp2-saturations.yaml",
        "sweep": {"name": "tiny", "grid": {"controller.gains.b2": [2.0, 5.0]}, "replicates": 1},
    }
    (root / "configs/studies/tiny.yaml").write_text(yaml.safe_dump(study), encoding="utf-8")
    stored = runs / "exp1-controllers" / "grnn_smc" / "metrics.json"
    mtime = stored.stat().st_mtime_ns
    res = cli("reproduce", root, "--out", runs, "--no-pdf")
    assert res.exit_code == 0, res.stderr
    assert stored.stat().st_mtime_ns == mtime  # the paper runs above are resumed, not redone
    assert (runs / "tiny" / "sweep.parquet").is_file()
    assert (root / "reports" / "index.html").is_file()
    assert "all" in res.stdout and "report files present" in res.stdout


#: Files the docs cite that a make target writes (not in the repository until it runs).
_WRITTEN_BY_MAKE = {"benchmarks/results.json"}  # make bench
#: A path of the source repository that an installed package does not have.
_REPO_ONLY = re.compile(r"(?<![\w/.])((?:tests|benchmarks|\.ci)/[\w./-]*\w)")


def test_shipped_configs_point_to_no_file_a_pip_user_lacks():
    """Issue 25.7: the configs ``init`` writes name no file of tests/, benchmarks/ or .ci/
    (the example's sample log says how to remake it with the scararepro command)."""
    bad = []
    for rel in packaged.packaged_files("configs"):
        if rel.endswith((".yaml", ".yml")):
            text = packaged.packaged(f"configs/{rel}").read_text(encoding="utf-8")
            bad += [(rel, m) for m in _REPO_ONLY.findall(text)]
    assert not bad, bad


def test_shipped_docs_name_repository_files_that_exist_and_say_where_they_are():
    """The packaged docs may cite the checkout's tests and benchmarks (how a number was
    checked), but every path they cite exists, and each doc that cites one says, under its
    title, that those files are in the source repository, not the installed package."""
    for rel in packaged.packaged_files("docs"):
        text = packaged.packaged(f"docs/{rel}").read_text(encoding="utf-8")
        cited = {m.split("::")[0].rstrip(".") for m in _REPO_ONLY.findall(text)}
        missing = [c for c in cited - _WRITTEN_BY_MAKE
                   if not (REPO / c).exists() and not any(REPO.glob(c))]  # fmt: skip
        assert not missing, (rel, missing)
        if cited:
            head = text.split("\n## ", 1)[0]
            assert "in the source repository (a checkout), not in the installed package" in head, (
                rel
            )
