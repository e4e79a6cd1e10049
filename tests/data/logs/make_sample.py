"""Regenerate configs/examples/sample.csv: the `twin` trial of hardware-vs-sim.yaml, simulated
at 1 kHz and exported in the log format every 10th sample (100 Hz). It is a SIMULATED log.

Run from the repository root:  .venv/bin/python tests/data/logs/make_sample.py
"""

import shutil
import tempfile
from pathlib import Path

from scararepro.config import load_experiment
from scararepro.results.export import export_run
from scararepro.results.runner import run_trial

ROOT = Path(__file__).resolve().parents[3]
CONFIG = ROOT / "configs" / "examples" / "hardware-vs-sim.yaml"
OUT = CONFIG.parent / "sample.csv"  # configs/ -> scararepro/data/configs/

if __name__ == "__main__":
    twin = next(t for t in load_experiment(CONFIG).trials if t.name == "twin")
    with tempfile.TemporaryDirectory() as tmp:
        run_trial(twin, Path(tmp) / "twin")
        (done,) = export_run(Path(tmp) / "twin", Path(tmp), "csv", every=10)
        shutil.move(done.path, OUT)
    print(f"{OUT}: {done.rows} rows, {OUT.stat().st_size / 1000:.0f} kB")
