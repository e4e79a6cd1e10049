"""Regenerate configs/examples/sample.csv and sample.mcap: the `twin` trial of
hardware-vs-sim.yaml, simulated at 1 kHz and exported every 10th sample (100 Hz), in the log
format and as an MCAP bag (``export --format mcap``, needs the ``ros`` extra; read by
hardware-vs-sim-bag.yaml). Both are SIMULATED logs.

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
        for fmt in ("csv", "mcap"):
            (done,) = export_run(Path(tmp) / "twin", Path(tmp), fmt, every=10)
            out = OUT.with_suffix(f".{fmt}")
            shutil.move(done.path, out)
            print(f"{out}: {done.rows} rows, {out.stat().st_size / 1000:.0f} kB")
