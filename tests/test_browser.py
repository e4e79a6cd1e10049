"""The built report as a reader opens it: headless Chromium at 1400 px and 400 px, the PDF
page by page with poppler (``pdftoppm``, ``pdftotext``, ``pdffonts``).

Marked ``browser`` and skipped when ``chromium`` or poppler is absent, so ``make test``
passes on a machine without them; CI installs both (``.ci/run``) and runs these tests
inside ``make test``. The report is built from small runs (T = 1 s), as in
``tests/test_report.py``, plus a synthetic sweep (its tables are the widest at 400 px).

Screenshots and page images are kept under ``reports/browser/`` of the source tree (CI
artefacts, not committed; ``check_report`` ignores that folder).

How the page is measured: ``--dump-dom`` of a small probe page that holds the report in an
``<iframe>`` of the wanted width (headless Chromium will not make a window narrower than
500 px, an iframe can be) and writes, after load, the report's ``scrollWidth`` against its
``innerWidth``, the computed body font family, every figure's rendered size, and the
smallest figure text in CSS px as shown (font size x rendered width / viewBox width).
"""

from __future__ import annotations

import html
import json
import re
import shutil
import subprocess
import tempfile
from pathlib import Path

import pytest
import yaml
from conftest import REPO

from scararepro.config import load_experiment
from scararepro.report import build as report
from scararepro.report import check as check_report
from scararepro.report.figures import BODY_PT
from scararepro.results.runner import run_experiment
from scararepro.sweeps.executors import SerialExecutor
from scararepro.sweeps.run import run_sweep
from scararepro.sweeps.spec import load_sweep

CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
POPPLER = ("pdftoppm", "pdftotext", "pdffonts")
pytestmark = [
    pytest.mark.browser,
    pytest.mark.skipif(not Path(CHROMIUM).exists(), reason="chromium not installed"),
    pytest.mark.skipif(
        not all(shutil.which(t) for t in POPPLER), reason="poppler-utils not installed"
    ),
]

#: The widths a reader opens the report at [CSS px]: a desktop window and a phone.
WIDTHS = (1400, 400)
#: Body text in CSS px (10 pt = 10 * 96 / 72 px).
BODY_PX = BODY_PT * 96 / 72
#: Smallest figure text at 400 px [CSS px]: the figures shrink to the phone's width there
#: (a 5.5 in figure in a ~380 px column), so they reach ~70 % of the body size, 9.3 px.
MIN_NARROW_FIG_PX = 9.0
#: A4 width and the @page side margin of report.css [pt].
A4_WIDTH_PT = 595.28
SIDE_MARGIN_PT = 14 * 72 / 25.4
ARTEFACTS = REPO / "reports" / check_report.BROWSER_DIR

FLAGS = (
    "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
    "--disable-background-networking", "--disable-component-update", "--disable-sync",
)  # fmt: skip

PROBE = """<!DOCTYPE html><html><head><meta charset="utf-8"></head>
<body style="margin:0"><iframe id="f" src="REPORT" style="width:WIDTHpx;height:2000px;border:0">
</iframe><script>
document.getElementById('f').addEventListener('load', function () {
  var w = this.contentWindow, d = w.document, out = {};
  try {
    var body = d.body, bodyPx = parseFloat(w.getComputedStyle(body).fontSize);
    var figs = Array.from(d.querySelectorAll('figure svg')), sizes = [], ids = [];
    var minFont = 1e9;
    figs.forEach(function (svg) {
      var r = svg.getBoundingClientRect(), vb = svg.viewBox && svg.viewBox.baseVal;
      sizes.push([r.width, r.height]);
      var fig = svg.closest('figure'); ids.push(fig ? fig.id : '');
      if (!(r.width > 0 && vb && vb.width > 0)) return;
      var k = r.width / vb.width;
      svg.querySelectorAll('text').forEach(function (t) {
        var fs = parseFloat(w.getComputedStyle(t).fontSize);
        if (fs > 0 && t.textContent.trim()) minFont = Math.min(minFont, fs * k);
      });
    });
    var wideRight = 0;
    d.querySelectorAll('.wide').forEach(function (b) {
      wideRight = Math.max(wideRight, b.getBoundingClientRect().right);
    });
    out = {scrollWidth: d.documentElement.scrollWidth, innerWidth: w.innerWidth,
           bodyFont: w.getComputedStyle(body).fontFamily, bodyPx: bodyPx,
           figureSizes: sizes, figureIds: ids, minFigFontPx: minFont, wideRight: wideRight,
           tables: d.querySelectorAll('table').length,
           tablesOutsideBox: Array.from(d.querySelectorAll('table')).filter(function (t) {
             return !(t.parentElement && t.parentElement.classList.contains('wide')); }).length,
           captionsInBox: d.querySelectorAll('.wide caption, .wide figcaption').length};
  } catch (e) { out = {error: String(e)}; }
  var pre = document.createElement('pre'); pre.id = 'probe';
  pre.textContent = JSON.stringify(out); document.body.appendChild(pre);
});
</script></body></html>
"""


def _run(tmp: Path, name: str, defaults: dict, trials: list[dict], out: Path) -> None:
    path = tmp / f"{name}.yaml"
    doc = {"experiment": name, "defaults": defaults, "trials": trials}
    path.write_text(yaml.safe_dump(doc, sort_keys=False), encoding="utf-8")
    run_experiment(load_experiment(path), out)


@pytest.fixture(scope="module")
def built(tmp_path_factory) -> Path:
    """A full report (HTML + PDF) of both paper experiments at T = 1 s and a sweep."""
    from test_sweep_report import fake_sweep

    tmp = tmp_path_factory.mktemp("browser")
    runs = tmp / "runs"
    short = {"timing": {"T": 1.0, "Ts": 0.002}, "plant": {"payload": {"mass": 1.0}}}
    _run(tmp, "exp1-controllers", {**short, "saturation": {"kind": "sin_atan"}}, [
        {"name": "nonadaptive_smc", "controller": {"kind": "smc"}},
        {"name": "grnn_smc", "controller": {"kind": "grnn"}},
        {"name": "mlp_smc", "controller": {"kind": "mlp"}},
    ], runs)  # fmt: skip
    _run(tmp, "exp2-saturations", {**short, "controller": {"kind": "grnn"}}, [
        {"name": "sat", "saturation": {"kind": "sat"}},
        {"name": "tanh", "saturation": {"kind": "tanh"}},
        {"name": "sin_atan", "saturation": {"kind": "sin_atan"}},
    ], runs)  # fmt: skip
    fake_sweep(runs, name="study-saturations", by_variant=True)
    # a logged trial and its simulation twin (the example config and its sample log)
    run_experiment(load_experiment(REPO / "configs/examples/hardware-vs-sim.yaml"), runs)
    # the hardware study, two plants x 2 replicates at T = 1 s
    hw = tmp / "hw.yaml"
    hw.write_text(
        f"base: {REPO / 'configs/paper/exp2-saturations.yaml'}\n"
        "defaults:\n  plant: {noise: {q_std: 1.0e-5}}\n  timing: {T: 1.0, Ts: 0.002}\n"
        "sweep:\n  name: study-hardware-realism\n  zip:\n"
        "    notes: [ideal plant, lag 20 Hz]\n    plant.actuator.bandwidth: [null, 20]\n"
        "  replicates: 2\n  base_seed: 0\n",
        encoding="utf-8",
    )
    run_sweep(load_sweep(hw), runs, executor=SerialExecutor(), engine="auto")
    out = tmp / "reports"
    report.build_report(runs, out, pdf=True)
    return out


def chromium(*args: str, timeout: float = 60) -> str:
    with tempfile.TemporaryDirectory() as profile:
        res = subprocess.run(
            [CHROMIUM, *FLAGS, f"--user-data-dir={profile}", *args],
            capture_output=True, text=True, timeout=timeout, check=False,
        )  # fmt: skip
    assert res.returncode == 0, res.stderr[-2000:]
    return res.stdout


def probe(built: Path, width: int) -> dict:
    page = built.parent / f"probe-{width}.html"  # beside, not inside, the report folder
    page.write_text(
        PROBE.replace("REPORT", f"reports/{check_report.HTML}").replace("WIDTH", str(width)),
        encoding="utf-8",
    )
    dom = chromium(
        "--allow-file-access-from-files", "--window-size=1500,2100",
        "--virtual-time-budget=10000", "--dump-dom", page.as_uri(),
    )  # fmt: skip
    m = re.search(r'<pre id="probe">(.*?)</pre>', dom, flags=re.S)
    assert m, "the probe script did not run"
    out = json.loads(html.unescape(m.group(1)))
    assert "error" not in out, out
    return out


@pytest.fixture(scope="module")
def measured(built) -> dict[int, dict]:
    ARTEFACTS.mkdir(parents=True, exist_ok=True)
    out = {}
    for w in WIDTHS:
        out[w] = probe(built, w)
        shot = ARTEFACTS / f"index-{w}px.png"
        chromium(f"--window-size={w},2000", f"--screenshot={shot}", (built / "index.html").as_uri())
        assert shot.is_file() and shot.stat().st_size > 0
    (ARTEFACTS / "measured.json").write_text(json.dumps(out, indent=1), encoding="utf-8")
    return out


@pytest.mark.parametrize("width", WIDTHS)
def test_page_does_not_scroll_sideways(measured, width):
    m = measured[width]
    assert m["innerWidth"] == width
    assert m["scrollWidth"] <= m["innerWidth"], m
    assert m["wideRight"] <= width  # the scroll boxes themselves fit the window
    assert m["tables"] > 0 and m["tablesOutsideBox"] == 0  # every table in its own box
    assert m["captionsInBox"] == 0  # captions outside the scroll boxes


@pytest.mark.parametrize("width", WIDTHS)
def test_every_figure_renders_and_its_text_is_legible(built, measured, width):
    m = measured[width]
    n_svg = (built / "index.html").read_text(encoding="utf-8").count("<svg")
    assert len(m["figureSizes"]) == n_svg >= len(check_report.FIGURES)
    assert all(w > 0 and h > 0 for w, h in m["figureSizes"])
    assert m["bodyPx"] == pytest.approx(BODY_PX, abs=0.01)
    floor = m["bodyPx"] if width >= 1000 else MIN_NARROW_FIG_PX
    assert m["minFigFontPx"] >= floor - 0.01, m["minFigFontPx"]


#: Figures added by issue 25 (point 4): the hardware study's ratios and the log/sim overlay.
NEW_FIGURES = ("fig-hardware-study", "fig14")


@pytest.mark.parametrize("width", WIDTHS)
def test_difference_hardware_and_log_figures_render(built, measured, width):
    """The figures that show the differences: Figs. 9-11 carry their difference panels, the
    hardware study and the log/twin overlay are drawn, each at a visible size."""
    m = measured[width]
    sizes = dict(zip(m["figureIds"], m["figureSizes"], strict=True))
    for fid in ("fig09", "fig10", "fig11", *NEW_FIGURES):
        w, h = sizes[fid]
        assert w > 0.8 * min(width, 700) * 0.5 and h > w * 0.3, (fid, w, h)
    page = (built / "index.html").read_text(encoding="utf-8")
    fig11 = page[page.index('<figure id="fig11"') :]
    fig11 = fig11[: fig11.index("</figure>")]
    assert "Running IAE(t) / IAE(t) of sin_atan" in fig11 and "minus ||e|| of sin_atan" in fig11
    assert "q1 log - twin" in page
    from scararepro.report.hardware_section import paper_ratios
    from scararepro.report.reference import load_reference

    rs, rt = paper_ratios(load_reference())  # the packaged table's, drawn in the legend
    assert f"sat / sin_atan: paper {rs:.3f}" in page and f"tanh / sin_atan: paper {rt:.3f}" in page


def test_computed_font_is_sans(measured):
    for m in measured.values():
        first = m["bodyFont"].split(",")[0].strip().strip("\"'")
        assert first == "DejaVu Sans" and "sans-serif" in m["bodyFont"], m["bodyFont"]


def _tool(*args: str) -> str:
    return subprocess.run(args, capture_output=True, text=True, check=True, timeout=60).stdout


def test_pdf_pages_numbers_fonts_and_widths(built):
    pdf = built / check_report.PDF
    ARTEFACTS.mkdir(parents=True, exist_ok=True)
    for old in ARTEFACTS.glob("page-*.png"):
        old.unlink()
    _tool("pdftoppm", "-r", "40", "-png", str(pdf), str(ARTEFACTS / "page"))
    pages = sorted(ARTEFACTS.glob("page-*.png"))
    n = len(pages)
    assert n >= 2
    text = _tool("pdftotext", "-layout", str(pdf), "-")
    for i in (1, n):
        assert re.search(rf"\b{i} / {n}\b", text), f"page number {i} / {n} missing"
    fonts = _tool("pdffonts", str(pdf))
    assert "DejaVuSans" in fonts.replace("-", "") and "Serif" not in fonts, fonts
    # tables fit the page: no word of any page lies in the side margins
    bbox = _tool("pdftotext", "-bbox", str(pdf), "-")
    words = re.findall(r'<word xMin="([\d.]+)" yMin="[\d.]+" xMax="([\d.]+)"[^>]*>([^<]*)<', bbox)
    assert words
    lo, hi = SIDE_MARGIN_PT - 1.0, A4_WIDTH_PT - SIDE_MARGIN_PT + 1.0
    outside = [(w, float(a), float(b)) for a, b, w in words if float(a) < lo or float(b) > hi]
    assert not outside, f"{len(outside)} words outside the text area, e.g. {outside[:5]}"
