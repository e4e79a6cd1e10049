"""End-to-end tests of ``scararepro report`` on small runs made here (T = 1 s).

One module-scoped build (with the PDF) serves most tests; damaged-input tests work on
copies of one small experiment and stop before any drawing. Oracles: the numbers in the
tables equal metrics.json (exactly in the CSV, to the 6 printed significant digits in
HTML), every expected file exists, figure bytes do not change between builds.
"""

from __future__ import annotations

import csv
import json
import re
import shutil
import subprocess
import sys
from html.parser import HTMLParser
from pathlib import Path

import pytest
import yaml

from scararepro.report import build as report
from scararepro.report import check as check_report
from scararepro.report import figures
from scararepro.report.reference import ENV_VAR, ReferenceValuesError, load_reference
from scararepro.results.runner import run_experiment, trial_dirname
from scararepro.results.storage import ResultsError

EVIL = "<script>alert(1)</script>"
#: Relative error of a number printed with 6 significant digits (half a unit of the 6th).
SIX_DIGITS_RTOL = 5e-6
SHORT = {"timing": {"T": 1.0, "Ts": 0.002}, "plant": {"payload": {"mass": 1.0}}}


def _run(tmp: Path, name: str, defaults: dict, trials: list[dict], out: Path) -> None:
    from scararepro.config import load_experiment

    doc = {"experiment": name, "defaults": defaults, "trials": trials}
    path = tmp / f"{name}.yaml"
    path.write_text(yaml.safe_dump(doc, sort_keys=False), encoding="utf-8")
    run_experiment(load_experiment(path), out)


@pytest.fixture(scope="module")
def runs(tmp_path_factory) -> Path:
    """exp1 (+ a trial with a hostile name), exp2, and another experiment with a logged trial."""
    tmp = tmp_path_factory.mktemp("runs")
    out = tmp / "runs"
    sin_atan = {**SHORT, "saturation": {"kind": "sin_atan"}}
    _run(tmp, "exp1-controllers", sin_atan, [
        {"name": "nonadaptive_smc", "controller": {"kind": "smc"}},
        {"name": "grnn_smc", "controller": {"kind": "grnn"}},
        {"name": "mlp_smc", "controller": {"kind": "mlp"}},
        {"name": EVIL, "controller": {"kind": "smc"}, "notes": EVIL},
    ], out)  # fmt: skip
    grnn = {**SHORT, "controller": {"kind": "grnn"}}
    _run(tmp, "exp2-saturations", grnn, [
        {"name": "sat", "saturation": {"kind": "sat"}},
        {"name": "tanh", "saturation": {"kind": "tanh"}},
        {"name": "sin_atan", "saturation": {"kind": "sin_atan"}},
    ], out)  # fmt: skip
    _run(tmp, "other-smoke", SHORT, [{"name": "hw", "controller": {"kind": "smc"}}], out)
    # stand in for a logged trial (written by scararepro.results.logs): only `source` differs
    mpath = out / "other-smoke" / "hw" / "metrics.json"
    m = json.loads(mpath.read_text())
    mpath.write_text(json.dumps({**m, "source": "log"}))
    return out


@pytest.fixture(scope="module")
def built(runs, tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("report") / "reports"
    index = report.build_report(runs, out, pdf=True)
    assert index == out / "index.html"
    return out


def metrics(runs: Path, exp: str, trial: str) -> dict:
    return json.loads((runs / exp / trial_dirname(trial) / "metrics.json").read_text())


class Doc(HTMLParser):
    """Collects element ids, start tags, and the cell text of every table by its figure id."""

    def __init__(self) -> None:
        super().__init__(convert_charrefs=True)
        self.ids: set[str] = set()
        self.tags: list[str] = []
        self.tables: dict[str, list[list[str]]] = {}
        self._div: str | None = None
        self._cell: list[str] | None = None
        self._svg_in_figure: dict[str, int] = {}
        self._figure: str | None = None

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        self.tags.append(tag)
        if "id" in a:
            self.ids.add(a["id"])
        if tag in ("div", "figure") and a.get("id", "").startswith("table"):
            self._div = a["id"]
            self.tables[self._div] = []
        if tag == "figure":
            self._figure = a.get("id")
        if tag == "svg" and self._figure:
            self._svg_in_figure[self._figure] = self._svg_in_figure.get(self._figure, 0) + 1
        if self._div and tag == "tr":
            self.tables[self._div].append([])
        if self._div and tag in ("td", "th"):
            self._cell = []

    def handle_endtag(self, tag):
        if tag in ("td", "th") and self._cell is not None and self._div:
            self.tables[self._div][-1].append("".join(self._cell).strip())
            self._cell = None
        if tag == "table":
            self._div = None
        if tag == "figure":
            self._figure = None

    def handle_data(self, data):
        if self._cell is not None:
            self._cell.append(data)


@pytest.fixture(scope="module")
def doc(built) -> Doc:
    d = Doc()
    d.feed((built / "index.html").read_text(encoding="utf-8"))
    d.close()
    return d


# ----------------------------------------------------------------------------- files
def test_every_figure_and_table_file_exists(built):
    assert check_report.missing_files(built) == []
    for f in check_report.FIGURES:
        assert (built / "figures" / f"{f}.svg").read_bytes().lstrip().startswith(b"<?xml")
        assert (built / "figures" / f"{f}.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert (built / "figures" / f"{f}.pdf").read_bytes()[:5] == b"%PDF-"
    assert (built / "report.pdf").read_bytes()[:5] == b"%PDF-"


def test_check_report_cli(built, tmp_path):
    ok = subprocess.run([sys.executable, "-m", "scararepro.report.check", str(built)],
                        capture_output=True, text=True)  # fmt: skip
    assert ok.returncode == 0, ok.stderr
    broken = tmp_path / "r"
    shutil.copytree(built, broken)
    (broken / "figures" / "fig07.png").unlink()
    (broken / "tables" / "table2.tex").write_bytes(b"")
    res = subprocess.run([sys.executable, "-m", "scararepro.report.check", str(broken)],
                         capture_output=True, text=True)  # fmt: skip
    assert res.returncode == 1
    assert "fig07.png" in res.stderr and "table2.tex" in res.stderr
    assert check_report.main([str(tmp_path / "nope")]) == 2


# ----------------------------------------------------------------------------- HTML
def test_html_parses_and_holds_every_figure_inline_and_every_table(doc, built):
    html = (built / "index.html").read_text(encoding="utf-8")
    for f in check_report.FIGURES:
        assert f in doc.ids
        assert doc._svg_in_figure.get(f) == 1, f  # one inline <svg> per figure
    assert {"table1", "table2"} <= set(doc.tables)
    for sec in ("summary", "claims", "differences", "audit", "audit-47", "other-runs"):
        assert sec in doc.ids
    # self-contained: nothing fetched from the network, no external files referenced
    attrs = _all_attrs(html)
    assert not [v for k, v in attrs if k == "src"]
    assert "<link" not in html and "@import" not in html
    assert all(v.startswith("#") for k, v in attrs if k == "xlink:href")
    assert set(re.findall(r"url\((.)", html)) <= {"#"}
    assert not [v for k, v in attrs if "http" in v and not k.startswith("xmlns")]
    # no two elements share an id (each inline SVG's ids are prefixed)
    ids = [v for k, v in attrs if k == "id"]
    assert len(ids) == len(set(ids))


def _all_attrs(html: str) -> list[tuple[str, str]]:
    out: list[tuple[str, str]] = []

    class P(HTMLParser):
        def handle_starttag(self, tag, attrs):
            out.extend((k, v or "") for k, v in attrs)

    P().feed(html)
    return out


def test_hostile_trial_name_is_escaped_everywhere(doc, built, runs):
    html = (built / "index.html").read_text(encoding="utf-8")
    assert EVIL not in html
    assert "&lt;script&gt;alert(1)&lt;/script&gt;" in html
    assert "script" not in doc.tags  # the parser never saw a <script> element
    rows = {r[0]: r for r in doc.tables["table1"][1:]}
    assert EVIL in rows  # the name itself is shown, as text
    assert EVIL not in (built / "tables" / "table1.md").read_text()
    assert "\\textless{}script\\textgreater{}" in (built / "tables" / "table1.tex").read_text()
    names = [r["trial"] for r in csv.DictReader((built / "tables" / "table1.csv").open())]
    assert EVIL in names  # CSV holds the raw name (quoted by the CSV rules if needed)


# ----------------------------------------------------------------------------- numbers
@pytest.mark.parametrize(("table", "exp"), [("table1", "exp1-controllers"),
                                            ("table2", "exp2-saturations")])  # fmt: skip
def test_table_numbers_equal_metrics_json(built, runs, doc, table, exp):
    ref = load_reference()
    base = report.claims.RATIO_REFERENCE[table]
    m_base = metrics(runs, exp, base)
    rows = list(csv.DictReader((built / "tables" / f"{table}.csv").open(encoding="utf-8")))
    assert [r["trial"] for r in rows][: len(ref[table])] == list(ref[table])
    html_rows = {r[0]: r for r in doc.tables[table][1:]}
    heads = doc.tables[table][0]
    for r in rows:
        m = metrics(runs, exp, r["trial"])
        # CSV: exact (repr round-trips a float)
        assert float(r["IAE"]) == m["IAE"] and float(r["ITAE"]) == m["ITAE"]
        assert float(r["T"]) == m["T"] and float(r["Ts"]) == m["Ts"] and r["units"] == m["units"]
        assert float(r["IAE_ratio"]) == m["IAE"] / m_base["IAE"]
        assert float(r["ITAE_ratio"]) == m["ITAE"] / m_base["ITAE"]
        if r["trial"] in ref[table]:
            p, pb = ref[table][r["trial"]], ref[table][base]
            assert float(r["paper_IAE"]) == float(p["IAE"])
            assert float(r["paper_ITAE"]) == float(p["ITAE"])
            assert float(r["paper_IAE_ratio"]) == float(p["IAE"]) / float(pb["IAE"])
        # HTML: 6 significant digits
        h = dict(zip(heads, html_rows[r["trial"]], strict=True))
        assert float(h["IAE (ours)"]) == pytest.approx(m["IAE"], rel=SIX_DIGITS_RTOL)
        assert float(h["ITAE (ours)"]) == pytest.approx(m["ITAE"], rel=SIX_DIGITS_RTOL)
        if r["trial"] in ref[table]:  # the paper's numbers are shown as printed
            assert float(h["IAE (paper)"]) == float(ref[table][r["trial"]]["IAE"])
        assert h["status"] == "ok"


def test_markdown_table_numbers(built, runs):
    lines = (built / "tables" / "table2.md").read_text().splitlines()
    head = [
        c.strip() for c in next(x for x in lines if x.startswith("| trial")).strip("|").split("|")
    ]
    body = [x for x in lines if x.startswith("| ") and not x.startswith("| trial")]
    assert len(body) == 3
    for line in body:
        cells = dict(zip(head, [c.strip() for c in line.strip("|").split("|")], strict=True))
        name = cells["trial"].replace("\\_", "_")
        assert float(cells["IAE (ours)"]) == pytest.approx(
            metrics(runs, "exp2-saturations", name)["IAE"], rel=SIX_DIGITS_RTOL
        )


def test_claims_and_audit_sections(built, runs):
    html = (built / "index.html").read_text(encoding="utf-8")
    ref = load_reference()
    for c in ref["claims"]:
        assert f'id="claim-{c["id"]}"' in html
    for item in ref["paper_inconsistencies"]:
        assert (item.replace("'", "&#39;").replace('"', "&#34;")) in html
    assert "table1.grnn_smc" in html and "table2.tanh" in html  # duplicated row found
    assert "Other runs" in html and "other-smoke" in html
    # the logged trial is marked: source column "log" and the row class
    row = re.search(r'<tr class="([^"]*)">\s*<td>hw</td><td>([^<]*)</td>', html)
    assert row is not None and "logged" in row.group(1).split() and row.group(2) == "log"


def test_figures_are_byte_identical_across_builds(built, runs, tmp_path):
    import matplotlib

    from scararepro.report import plots

    paper, _ = report.load_results(runs)
    variants = report._variants(paper["exp2-saturations"])
    with matplotlib.rc_context(figures.RC):  # a second build of three of the figures
        report.saturation_figure(tmp_path)
        figures.save_figure(plots.fig_control(variants[2]), tmp_path, "fig12")
        figures.save_figure(plots.fig_error_hist(variants), tmp_path, "fig13")
    files = sorted(p.name for p in tmp_path.iterdir())
    assert len(files) == 3 * 3
    for name in files:
        assert (tmp_path / name).read_bytes() == (built / "figures" / name).read_bytes(), name


# ----------------------------------------------------------------------------- bad input
@pytest.fixture
def small_runs(runs, tmp_path) -> Path:
    """A copy of the small 'other-smoke' experiment, to be damaged by a test."""
    out = tmp_path / "runs"
    shutil.copytree(runs / "other-smoke", out / "other-smoke")
    return out


def _damage_json(r: Path) -> Path:
    p = r / "other-smoke" / "hw" / "metrics.json"
    p.write_text('{"IAE": 1.0,')
    return p


def _drop_parquet(r: Path) -> Path:
    shutil.copytree(r / "other-smoke", r / "exp1-controllers")  # paper experiments need series
    man = r / "exp1-controllers" / "manifest.json"
    man.write_text(man.read_text().replace('"other-smoke"', '"exp1-controllers"'))
    p = r / "exp1-controllers" / "hw" / "series.parquet"
    p.unlink()
    return p


def _garbage_parquet(r: Path) -> Path:
    p = _drop_parquet(r)
    p.write_bytes(b"PAR1 this is not parquet")
    return p


def _drop_folder(r: Path) -> Path:
    shutil.rmtree(r / "other-smoke" / "hw")
    return r / "other-smoke" / "hw"


def _bad_manifest(r: Path) -> Path:
    p = r / "other-smoke" / "manifest.json"
    p.write_text(p.read_text().replace('"dir": "hw"', '"dir": "../hw"'))
    return p


@pytest.mark.parametrize(
    ("damage", "expect"),
    [
        (_damage_json, "damaged JSON"),
        (_drop_parquet, "missing"),
        (_garbage_parquet, "damaged Parquet"),
        (_drop_folder, "trial folder missing"),
        (_bad_manifest, "must be a folder name"),
    ],
)
def test_damaged_results_give_a_one_line_error(small_runs, damage, expect, cli, tmp_path):
    where = damage(small_runs)
    with pytest.raises(ResultsError) as exc:
        report.load_results(small_runs)
    msg = str(exc.value)
    assert expect in msg and str(where.name) in msg and "\n" not in msg
    res = cli("report", small_runs, "-o", tmp_path / "out", "--no-pdf")
    assert res.exit_code == 2
    assert res.stderr.startswith("error: ") and res.stderr.count("\n") == 1
    assert expect in res.stderr
    assert not (tmp_path / "out" / "index.html").exists()


def test_missing_or_empty_runs_dir(cli, tmp_path):
    res = cli("report", tmp_path / "nope", "-o", tmp_path / "out")
    assert res.exit_code == 2 and "no such results folder" in res.stderr
    (tmp_path / "empty").mkdir()
    res = cli("report", tmp_path / "empty", "-o", tmp_path / "out")
    assert res.exit_code == 2 and "no experiment" in res.stderr


def test_reference_values_missing_or_damaged(monkeypatch, tmp_path, small_runs, cli):
    monkeypatch.setenv(ENV_VAR, str(tmp_path / "absent.yaml"))
    with pytest.raises(ReferenceValuesError, match="absent.yaml: paper reference values missing"):
        load_reference()
    res = cli("report", small_runs, "-o", tmp_path / "out")
    assert res.exit_code == 2 and "absent.yaml" in res.stderr
    bad = tmp_path / "bad.yaml"
    bad.write_text("table1: {a: {IAE: x, ITAE: 1}}\ntable2: {}\nclaims: []\n"
                   "paper_inconsistencies: []\n")  # fmt: skip
    with pytest.raises(ReferenceValuesError, match=r"table1\.a: expected numbers"):
        load_reference(bad)
    bad.write_text("table1: [")
    with pytest.raises(ReferenceValuesError, match="cannot read as YAML"):
        load_reference(bad)


def test_without_paper_experiments_the_report_says_so(small_runs, tmp_path):
    out = tmp_path / "out"
    report.build_report(small_runs, out, pdf=False)
    html = (out / "index.html").read_text(encoding="utf-8")
    assert "exp1-controllers</code> was not found" in html
    assert "exp2-saturations</code> was not found" in html
    missing = check_report.missing_files(out, pdf=False)
    assert "figures/fig02.svg" not in missing  # Fig. 2 needs no trial data
    assert "figures/fig04.svg" in missing and "tables/table1.csv" in missing


# ----------------------------------------------------------------------------- wiring
def test_run_does_not_import_matplotlib_or_weasyprint():
    code = ("import sys, scararepro.cli.app, scararepro.results.runner, scararepro.cli.console, "
            "scararepro.core.sim, scararepro.report.build, scararepro.report.claims, "
            "scararepro.report.check; "
            "print([m for m in ('matplotlib', 'weasyprint') if m in sys.modules])")  # fmt: skip
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    assert res.stdout.strip() == "[]"


def test_pdf_unavailable_is_reported(monkeypatch, tmp_path):
    monkeypatch.setitem(sys.modules, "weasyprint", None)  # import raises ImportError
    with pytest.raises(report.PdfUnavailable, match="--no-pdf"):
        report.write_pdf("<p>x</p>", tmp_path / "r.pdf")


def test_model_doc_sections_are_rendered_markdown_never_cut(tmp_path):
    doc = tmp_path / "model.md"
    long = " ".join(["word"] * 400) + " end."
    doc.write_text(
        "# Title\n\nintro\n\n## 1. `Equations`\n\n| a | b |\n|---|---|\n\n```\ncode\n```\n\n"
        "First   **prose**\nwith `x = 1`.\n\nSecond.\n\n### 1.1 Sub\nThe plant:\n\n* a\n* b\n\n"
        f"### 1.2 Long\n{long}\n\n### 1.3 Raw\n<script>x</script> and 1 < 2\n"
    )
    out = report.model_doc_sections(doc)
    assert [d["level"] for d in out] == ["2", "3", "3", "3"]
    assert out[0]["heading"] == "1. <code>Equations</code>"
    html0 = " ".join(out[0]["html"].split())
    assert (
        html0.startswith('<div class="wide"><table>') and "<pre><code>code </code></pre>" in html0
    ), html0
    assert html0.endswith("<p>First <strong>prose</strong> with <code>x = 1</code>.</p>")
    assert "<li>a</li>" in out[1]["html"] and out[1]["html"].startswith("<p>The plant:</p>")
    assert out[2]["html"].rstrip().endswith("end.</p>"), "a long paragraph is quoted whole"
    assert "<script>" not in out[3]["html"] and "&lt;script&gt;" in out[3]["html"]
    assert report.model_doc_sections(tmp_path / "absent.md") == []


def test_packaged_model_doc_quotes_have_no_raw_markdown():
    for d in report.model_doc_sections():
        text = re.sub(r"<code>.*?</code>", "", str(d["html"]), flags=re.S)
        assert "**" not in text and "`" not in text and not text.rstrip().endswith("...</p>"), d
        assert not re.search(r":</p>\s*$", str(d["html"])), ("colon with nothing after", d)


def test_cli_report_happy_path_and_missing_weasyprint(small_runs, cli, tmp_path, monkeypatch):
    res = cli("report", small_runs, "-o", tmp_path / "a", "--no-pdf")
    assert res.exit_code == 0, res.stderr
    assert (tmp_path / "a" / "index.html").is_file() and not (
        tmp_path / "a" / "report.pdf"
    ).exists()
    monkeypatch.setitem(sys.modules, "weasyprint", None)  # import raises ImportError
    res = cli("report", small_runs, "-o", tmp_path / "b")
    assert res.exit_code == 1
    assert res.stderr.startswith("error: report.pdf not written") and "--no-pdf" in res.stderr
    assert (tmp_path / "b" / "index.html").is_file()  # the HTML is written before the PDF


def test_sweep_manifests_are_left_to_the_sweep_section(small_runs, tmp_path):
    """A sweep folder lists trials it did not store; it must not break 'Other runs'."""
    import json

    sweep = small_runs / "study-x"
    sweep.mkdir()
    man = {"schema_version": 1, "kind": "sweep", "experiment": "study-x",
           "trials": [{"name": "never-stored", "dir": "never-stored"}]}  # fmt: skip
    (sweep / "manifest.json").write_text(json.dumps(man))
    paper, other = report.load_results(small_runs)
    assert paper == {} and [o.name for o in other] == ["other-smoke"]


def test_inline_css_is_not_escaped(built):
    """The stylesheet reaches the browser as written: no entity inside <style>."""
    html = (built / "index.html").read_text(encoding="utf-8")
    style = html[html.index("<style>") + len("<style>") : html.index("</style>")]
    assert not re.search(r"&(#\d+|quot|amp|lt|gt);", style), style[:200]
    assert 'font-family: "DejaVu Sans", sans-serif' in style
    assert 'content: " (log)"' in style


# ----------------------------------------------------------------------------- stale output
def test_a_build_leaves_only_its_own_files_and_check_report_verifies_them(
    built, small_runs, tmp_path
):
    """Rebuilding an old full report without the paper runs and without the PDF must remove
    the old tables, figures and report.pdf; the manifest then lists exactly what is there."""
    out = tmp_path / "old"
    shutil.copytree(built, out)
    (out / "figures" / "sweep-old-1.svg").write_text("<svg/>")  # a figure of an old sweep
    (out / check_report.BROWSER_DIR).mkdir()
    (out / check_report.BROWSER_DIR / "index-400px.png").write_bytes(b"png")  # CI artefact
    (out / "notes.txt").write_text("mine")  # not a report file: kept, and flagged
    report.build_report(small_runs, out, pdf=False)
    assert not (out / "report.pdf").exists()
    assert not list((out / "tables").iterdir())
    figs = sorted(p.name for p in (out / "figures").iterdir())
    assert figs == ["fig02.pdf", "fig02.png", "fig02.svg"]
    assert (out / "notes.txt").read_text() == "mine"
    listed = json.loads((out / check_report.MANIFEST).read_text())["files"]
    assert sorted(listed) == ["docs/model.md"] + ["figures/" + f for f in figs] + ["index.html"]
    assert check_report.manifest_problems(out) == [f"not from this build: {out / 'notes.txt'} "
                                                   f"(not in {check_report.MANIFEST})"]  # fmt: skip
    (out / "notes.txt").unlink()
    assert check_report.manifest_problems(out) == []
    # a changed file, a stray file and a lost manifest are each caught
    (out / "figures" / "fig02.svg").write_text("<svg>edited</svg>")
    (out / "tables" / "table1.csv").write_text("stale\n")
    problems = "\n".join(check_report.manifest_problems(out))
    assert "changed:" in problems and "fig02.svg" in problems
    assert "not from this build:" in problems and "table1.csv" in problems
    (out / check_report.MANIFEST).unlink()
    assert check_report.manifest_problems(out)[0].startswith("missing:")
    assert check_report.main([str(out), "--no-pdf"]) == 1


def test_check_report_accepts_a_fresh_full_build(built):
    assert check_report.manifest_problems(built) == []
    assert check_report.main([str(built)]) == 0


def test_summary_lists_every_claim_with_a_verdict(built):
    """Every claim of the registry is in the summary with a verdict, its "depends on" line and
    its registration status; runs that are not the paper scenario (these are 2 s long) are
    judged under their own scenario's name, never as the paper's."""
    html = (built / "index.html").read_text(encoding="utf-8")
    summary = html[html.index('id="summary"') : html.index("</table>", html.index('id="summary"'))]
    ids = check_report.claim_ids()
    assert len(ids) == len(set(ids)) >= 14
    verdicts = ("not reproduced", "partly reproduced", "reproduced", "inconclusive", "not assessed")
    for cid in ids:
        row = summary[summary.index(f'href="#claim-{cid}"') :].split("</tr>")[0]
        assert any(v in row for v in verdicts), (cid, row[:300])
        assert '<td class="depends">' in row and '<td class="registration">' in row
        assert ("written before the result" in row) or ("changed after the first verdict" in row)
    row = summary[summary.index('href="#claim-table1-order"') :].split("</tr>")[0]
    assert "modified scenario" in row and "not the paper" in row
    claims_sec = html[html.index('id="claims"') :]
    assert "Depends on:" in claims_sec and "Registration:" in claims_sec
    assert "changed 2 times since" in claims_sec  # robustness-payload's declared changes


def test_header_names_the_packaged_paper_values_by_digest_not_path(built, monkeypatch, tmp_path):
    """Issue 25.7: "paper values from packaged copy ..., sha256 ..." (the digest of the file
    read), never the absolute path of the installed package; another copy is named."""
    import hashlib

    from scararepro.report.reference import ENV_VAR, load_reference, packaged_path, source_text

    page = (built / "index.html").read_text(encoding="utf-8")
    digest = hashlib.sha256(packaged_path().read_bytes()).hexdigest()
    head = page[page.index("paper values from") :][:300]
    assert f"packaged copy (scararepro/data/reference-values.yaml), sha256 {digest[:12]}" in head
    assert str(packaged_path()) not in page
    other = tmp_path / "mine.yaml"
    other.write_bytes(packaged_path().read_bytes() + b"\n# my copy\n")
    monkeypatch.setenv(ENV_VAR, str(other))
    ref = load_reference()
    want = hashlib.sha256(other.read_bytes()).hexdigest()[:12]
    assert source_text(ref) == f"{other} (${ENV_VAR}), sha256 {want}…"


def test_constant_columns_go_to_the_caption_and_the_ratio_sits_by_its_metric(built, doc):
    """Issue 25.7: Table 2's controller, source, units, T and Ts are one value each: named in
    the caption, not repeated per row; saturation differs and stays; the CSV keeps all."""
    heads = doc.tables["table2"][0]
    for gone in ("controller", "source", "error units", "T [s]", "Ts [s]"):
        assert gone not in heads, heads
    assert "saturation" in heads and "status" in heads
    i = heads.index("IAE (ours)")
    assert heads[i : i + 4] == ["IAE (ours)", "IAE (paper)", "IAE / ref (ours)",
                                "IAE / ref (paper)"]  # fmt: skip
    page = (built / "index.html").read_text(encoding="utf-8")
    cap = page[page.index('<figure class="table" id="table2"') :]
    cap = cap[: cap.index("</figcaption>")]
    assert "The same in every row (columns of the CSV): source sim, controller grnn" in cap
    assert "T [s] 1," in cap
    csv_head = (built / "tables" / "table2.csv").read_text().splitlines()[0].split(",")
    assert {"controller", "source", "units", "T", "Ts"} <= set(csv_head)


def test_a_column_that_varies_is_kept():
    rows = [{"trial": "a", "status": "ok", "controller": "smc", "T": 1.0},
            {"trial": "b", "status": "ok", "controller": "grnn", "T": 1.0},
            {"trial": "c", "status": "not run"}]  # fmt: skip
    tab = report.TableData("table1", "t", "a", rows)
    assert "controller" in tab.headers() and "T [s]" not in tab.headers()
    assert tab.constant() == {"T": 1.0} and len(tab.cells(rows[0])) == len(tab.headers())
    assert tab.numeric()[tab.headers().index("IAE (ours)")] is True


def test_quoted_doc_tables_are_boxed_by_the_renderer(tmp_path):
    """Each table of a quoted docs section is wrapped in its own div.wide by markdown-it's
    table rules; text that only mentions a table (a code span) is left alone."""
    md = tmp_path / "m.md"
    md.write_text(
        "## 1 A\n\nTwo tables and `<table>` in code:\n\n| a | b |\n|---|---|\n| 1 | 2 |\n\n"
        "## 2 B\n\nOne:\n\n| c |\n|---|\n| 3 |\n",
        encoding="utf-8",
    )
    secs = report.model_doc_sections(md)
    html = "".join(str(s["html"]) for s in secs)
    assert html.count('<div class="wide"><table>') == html.count("<table>") == 2
    assert html.count("</table></div>") == 2 and "<code>&lt;table&gt;</code>" in html
