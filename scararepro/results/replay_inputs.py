"""What ``scararepro observe`` reads besides the log: a run's stored config, a log's stamp.

``observe --run RESULTS/EXPERIMENT`` replays a trial with the resolved config that its
manifest recorded (``--set`` applied on top, last, as everywhere). A log written by
``scararepro export`` carries the ``config_hash`` of the trial it came from, which
``observe`` compares with the trial it replays.
"""

from __future__ import annotations

import copy
import json
import re
from pathlib import Path

from scararepro.config import (
    AnyTrialConfig,
    ConfigError,
    Experiment,
    LogTrialConfig,
    TrialConfig,
    parse_overrides,
    set_path,
    validate_trial,
)
from scararepro.results.storage import MANIFEST, ResultsError, read_manifest

_HASH_RE = re.compile(r"config_hash ([0-9a-f]{16})\b")


def experiment_of_run(run_dir: Path, overrides: list[str]) -> Experiment:
    """The experiment stored in ``run_dir/manifest.json`` (its ``resolved_config``).

    Raises :class:`~scararepro.config.ConfigError` for a missing or damaged manifest, or an
    override that does not validate.
    """
    run_dir = Path(run_dir)
    try:
        man = read_manifest(run_dir)
    except ResultsError as exc:
        raise ConfigError(f"--run {run_dir}: {exc}") from None
    resolved = man.get("resolved_config")
    if not isinstance(resolved, list) or not resolved:
        raise ConfigError(f"{run_dir / MANIFEST}: no resolved_config to replay")
    sets = parse_overrides(overrides)
    trials: list[AnyTrialConfig] = []
    for i, raw in enumerate(resolved):
        d = copy.deepcopy(raw)
        for k, v in sets:
            set_path(d, k, v)
        origins = {"": ("resolved_config", i), **{k: ("--set", k) for k, _ in sets}}
        model = LogTrialConfig if d.get("source") == "log" else TrialConfig
        trials.append(
            validate_trial(
                d,
                file=str(run_dir / MANIFEST),
                lines={},
                override_keys={},
                model=model,
                key_origins=origins,
            )  # fmt: skip
        )
    return Experiment(
        name=str(man.get("experiment", run_dir.name)),
        description=str(man.get("description", "")),
        source_path=str(run_dir / MANIFEST),
        trials=tuple(trials),
        raw={},
    )


def log_config_hash(path: Path) -> str | None:
    """The ``config_hash`` stamped in a log's header by ``scararepro export``, or None."""
    path = Path(path)
    try:
        if path.suffix.lower() == ".parquet":
            import pyarrow.parquet as pq

            meta = pq.read_schema(path).metadata or {}
            lines = json.loads(meta.get(b"scararepro", b"[]"))
        else:
            lines = []
            with open(path, encoding="utf-8", errors="replace") as fh:
                for line in fh:
                    if not line.startswith("#"):
                        break
                    lines.append(line)
    except (OSError, ValueError, TypeError):
        return None
    for line in lines:
        m = _HASH_RE.search(str(line))
        if m:
            return m.group(1)
    return None
