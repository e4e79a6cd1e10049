"""Loading user code: the ``scararepro.plugins`` entry points and a config's ``plugins:`` key.

A plugin is a Python module that registers entries in the registries (a saturation, a
controller kind, a metric, a hardware effect, a reference trajectory: :data:`REGISTRIES`)
when it is imported. Two ways to load one, as the ecosystem does (pytest, Sphinx):

* **installed**: a distribution declares an entry point in the group :data:`GROUP`
  (``[project.entry-points."scararepro.plugins"] my = "my_pkg.sat"``); every one is loaded
  the first time a config is loaded in a process (:func:`load_installed`; set
  ``SCARAREPRO_DISABLE_PLUGIN_AUTOLOAD=1`` to skip them). An entry point naming a function
  (``my_pkg:register``) is called with no arguments after its module is imported;
* **named by a config**: the experiment file's top-level ``plugins:`` list, each item a
  module name (``my_pkg.sat``, imported from ``sys.path``) or a ``.py`` file (a path
  relative to the config file's folder) (:func:`load`).

Each new entry is checked by its registry's contract (:mod:`scararepro.core.contracts`) as
it is loaded; a plugin that fails to import, registers nothing, or registers an entry that
breaks its contract is unloaded again (its entries removed) and :class:`PluginError` (one
line) says why. What was loaded is :func:`loaded` (:class:`Plugin`: source, name, version
or the file's SHA-256, what it registered), which the manifest records.

Layering: the config layer calls this module before it validates a trial (the schema reads
the registries' names), so it sits below :mod:`scararepro.config` and above the registries
and their contracts.
"""

from __future__ import annotations

import importlib
import importlib.util
import os
import sys
from collections.abc import Callable, Iterable
from dataclasses import asdict, dataclass, field
from importlib import metadata
from pathlib import Path
from types import ModuleType
from typing import Any

from scararepro.core import contracts
from scararepro.core.contracts import ContractError
from scararepro.core.controllers import CONTROLLERS
from scararepro.core.hardware import EFFECTS
from scararepro.core.metric_registry import METRICS
from scararepro.core.saturation import SATURATIONS
from scararepro.core.settings import ControllerSettings
from scararepro.core.trajectory_registry import TRAJECTORIES
from scararepro.digest import file_sha256

#: The entry-point group of installed plugins.
GROUP = "scararepro.plugins"
#: Set (to anything but ``""`` or ``0``) to load no installed plugin.
DISABLE_ENV = "SCARAREPRO_DISABLE_PLUGIN_AUTOLOAD"

#: The registries a plugin may add to, by the name :class:`Plugin` records them under.
REGISTRIES: dict[str, dict[str, Any]] = {
    "saturation": SATURATIONS,  # type: ignore[dict-item]
    "controller": CONTROLLERS,  # type: ignore[dict-item]
    "metric": METRICS,  # type: ignore[dict-item]
    "effect": EFFECTS,  # type: ignore[dict-item]
    "trajectory": TRAJECTORIES,  # type: ignore[dict-item]
}

#: ``controller_for(kind)``: the controller section an observer's contract builds it from.
ControllerFor = Callable[[str], ControllerSettings]


class PluginError(Exception):
    """A plugin that cannot be loaded; ``str()`` is one line."""


@dataclass(frozen=True)
class Plugin:
    """One loaded plugin: what computed a result, as the manifest records it.

    Attributes
    ----------
    source : ``entry_point``, ``module`` or ``file``.
    name : the entry point's name, the module's name, or the file's name.
    spec : as written: ``module:attr`` of an entry point, the module name, the config's item.
    version : the distribution's version (an entry point's, or the one that installs the
        module), else the module's ``__version__``, else None.
    sha256 : the SHA-256 of the module's file (a file plugin, or a module that is one
        file), else None.
    path : the module's file (absolute), else None.
    distribution : the installed distribution that provides it, else None.
    registered : ``"registry:name"`` of every entry it added.
    """

    source: str
    name: str
    spec: str
    version: str | None = None
    sha256: str | None = None
    path: str | None = None
    distribution: str | None = None
    registered: tuple[str, ...] = field(default=())

    @property
    def key(self) -> str:
        """What identifies it in a process: a file's path, a module's name, an entry point."""
        if self.source == "file":
            return f"file:{self.path}"
        if self.source == "entry_point":
            return f"entry_point:{self.distribution}:{self.name}"
        return f"module:{self.name}"

    def record(self) -> dict[str, Any]:
        """The manifest's record (JSON)."""
        d = asdict(self)
        d["registered"] = list(self.registered)
        return d


_LOADED: dict[str, Plugin] = {}
#: ``(registry, name) -> Plugin`` of every entry a plugin added.
_ORIGIN: dict[tuple[str, str], Plugin] = {}


def loaded() -> list[Plugin]:
    """Every plugin loaded in this process, in load order."""
    return list(_LOADED.values())


def origin(registry: str, name: str) -> Plugin | None:
    """The plugin that registered ``name`` in ``registry``, or None (a built-in)."""
    return _ORIGIN.get((registry, name))


def _snapshot() -> dict[str, set[str]]:
    return {r: set(reg) for r, reg in REGISTRIES.items()}


def _added(before: dict[str, set[str]]) -> list[tuple[str, str]]:
    return [(r, n) for r, reg in REGISTRIES.items() for n in reg if n not in before[r]]


def _roll_back(added: Iterable[tuple[str, str]], module: str | None) -> None:
    for r, n in added:
        REGISTRIES[r].pop(n, None)
    if module is not None:
        sys.modules.pop(module, None)


def _reason(exc: BaseException) -> str:
    text = " ".join(str(exc).split()) or "(no message)"
    return f"{type(exc).__name__}: {text}"


def _import_and_check(
    load: Callable[[], Any], what: str, module: str | None, controller_for: ControllerFor
) -> list[tuple[str, str]]:
    """Run ``load`` (an import), then the contract of every entry it added; on any failure
    remove what it added and raise :class:`PluginError`. Returns the added entries."""
    before = _snapshot()
    try:
        load()
    except Exception as exc:  # an import error, a SyntaxError, a failing register call
        _roll_back(_added(before), module)
        raise PluginError(f"{what}: import failed: {_reason(exc)}") from None
    added = _added(before)
    if not added:
        _roll_back(added, module)
        raise PluginError(
            f"{what}: registered nothing (expected a register call: saturation.register, "
            "controllers.register_controller, metrics.register_metric, "
            "hardware.register_effect or trajectory_registry.register_trajectory)"
        )
    for r, n in added:
        try:
            contracts.check(r, REGISTRIES[r][n], controller_for)
        except ContractError as exc:
            _roll_back(added, module)
            raise PluginError(f"{what}: fails the {r} contract: {exc}") from None
    return added


def _keep(plugin: Plugin, added: list[tuple[str, str]]) -> Plugin:
    plugin = Plugin(**{**asdict(plugin), "registered": tuple(f"{r}:{n}" for r, n in added)})
    _LOADED[plugin.key] = plugin
    for r, n in added:
        _ORIGIN[(r, n)] = plugin
    return plugin


def _distribution_of(module: str) -> tuple[str | None, str | None]:
    """``(distribution, version)`` that installs the top-level package of ``module``."""
    top = module.split(".")[0]
    names = metadata.packages_distributions().get(top) or []
    for dist in names:
        try:
            return dist, metadata.version(dist)
        except metadata.PackageNotFoundError:
            continue
    return None, None


def _module_file(mod: ModuleType | None) -> tuple[str | None, str | None]:
    path = getattr(mod, "__file__", None)
    if not path or not os.path.isfile(path):
        return None, None
    return os.path.abspath(path), file_sha256(path)


def load_file(spec: str, base: Path, controller_for: ControllerFor) -> Plugin:
    """Import the ``.py`` file ``spec`` (relative to ``base``) as a plugin; raises PluginError.

    The module is named ``scararepro_plugin_<stem>_<sha256[:12]>`` in ``sys.modules``. The
    same file loaded again is not imported again; a file that changed since it was loaded
    in this process is refused (restart the process).
    """
    p = Path(spec).expanduser()
    if not p.is_absolute():
        p = base / p
    path = os.path.normpath(p.absolute())
    if not os.path.isfile(path):
        raise PluginError(f"{spec}: no such file ({path})")
    try:
        sha = file_sha256(path)
    except OSError as exc:
        raise PluginError(f"{spec}: cannot read ({_reason(exc)})") from None
    hit = _LOADED.get(f"file:{path}")
    if hit is not None:
        if hit.sha256 != sha:
            raise PluginError(
                f"{spec}: changed since it was loaded in this process; start a new one"
            )
        return hit
    stem = "".join(c if c.isalnum() else "_" for c in Path(path).stem)
    name = f"scararepro_plugin_{stem}_{sha[:12]}"

    def load() -> None:
        mspec = importlib.util.spec_from_file_location(name, path)
        if mspec is None or mspec.loader is None:
            raise ImportError(f"cannot import {path}")
        mod = importlib.util.module_from_spec(mspec)
        sys.modules[name] = mod
        mspec.loader.exec_module(mod)

    added = _import_and_check(load, spec, name, controller_for)
    version = getattr(sys.modules.get(name), "__version__", None)
    return _keep(
        Plugin("file", Path(path).name, spec, version=version, sha256=sha, path=path), added
    )


def load_module(spec: str, controller_for: ControllerFor) -> Plugin:
    """Import the module ``spec`` (a dotted name on ``sys.path``) as a plugin."""
    hit = _LOADED.get(f"module:{spec}")
    if hit is not None:
        return hit
    if not all(part.isidentifier() for part in spec.split(".")):
        raise PluginError(f"{spec}: expected a module name (a.b.c) or a .py file")
    if spec in sys.modules:
        raise PluginError(
            f"{spec}: already imported in this process, so what it registers cannot be seen; "
            "name it only in plugins:"
        )
    added = _import_and_check(lambda: importlib.import_module(spec), spec, spec, controller_for)
    mod = sys.modules.get(spec)
    dist, version = _distribution_of(spec)
    path, sha = _module_file(mod)
    if version is None:
        version = getattr(mod, "__version__", None)
    return _keep(Plugin("module", spec, spec, version, sha, path, distribution=dist), added)


def load(spec: str, base: Path, controller_for: ControllerFor) -> Plugin:
    """One item of a config's ``plugins:``: a ``.py`` file (ends in ``.py`` or has a path
    separator) relative to ``base``, else a module name."""
    if not isinstance(spec, str) or not spec.strip():
        raise PluginError(f"{spec!r}: expected a module name or a .py file")
    if spec.endswith(".py") or "/" in spec or os.sep in spec:
        return load_file(spec, base, controller_for)
    return load_module(spec, controller_for)


def autoload_disabled() -> bool:
    return os.environ.get(DISABLE_ENV, "") not in ("", "0")


def load_installed(controller_for: ControllerFor) -> list[Plugin]:
    """Load every entry point of :data:`GROUP` not loaded yet; raises PluginError naming the
    entry point and its distribution. Returns the installed plugins loaded in this process.
    """
    if autoload_disabled():
        return [p for p in _LOADED.values() if p.source == "entry_point"]
    for ep in sorted(metadata.entry_points(group=GROUP), key=lambda e: e.name):
        dist = ep.dist.name if ep.dist is not None else None
        version = ep.dist.version if ep.dist is not None else None
        key = f"entry_point:{dist}:{ep.name}"
        if key in _LOADED:
            continue
        what = f"entry point {ep.name!r} ({ep.value}) of {dist or '?'} {version or ''}".rstrip()
        mod_name = ep.module
        fresh = mod_name not in sys.modules

        def run(ep: metadata.EntryPoint = ep) -> None:
            obj = ep.load()
            if ep.attr is not None and callable(obj):
                obj()

        added = _import_and_check(run, what, mod_name if fresh else None, controller_for)
        path, sha = _module_file(sys.modules.get(mod_name))
        _keep(
            Plugin("entry_point", ep.name, ep.value, version, sha, path, distribution=dist),
            added,
        )
    return [p for p in _LOADED.values() if p.source == "entry_point"]


def ensure(refs: Iterable[Any], controller_for: ControllerFor) -> None:
    """Load the plugins a trial names (``TrialConfig.plugins``) that this process lacks: a
    worker process started without the parent's imports (spawn, Dask) runs the same code."""
    for ref in refs:
        if ref.source == "file":
            if f"file:{ref.path}" not in _LOADED:
                try:
                    same = file_sha256(ref.path) == ref.sha256
                except OSError as exc:
                    raise PluginError(f"{ref.path}: cannot read ({_reason(exc)})") from None
                if not same:
                    raise PluginError(f"{ref.path}: changed since the trial was configured")
                load_file(ref.path, Path("/"), controller_for)
        elif ref.source == "module":
            if f"module:{ref.name}" not in _LOADED:
                load_module(ref.name, controller_for)
        elif f"entry_point:{ref.distribution}:{ref.name}" not in _LOADED:
            load_installed(controller_for)


def forget(plugin: Plugin) -> None:
    """Unload ``plugin``: remove its entries and its module (for tests)."""
    for item in plugin.registered:
        r, n = item.split(":", 1)
        REGISTRIES[r].pop(n, None)
        _ORIGIN.pop((r, n), None)
    _LOADED.pop(plugin.key, None)
    if plugin.source == "file" and plugin.sha256:
        stem = "".join(c if c.isalnum() else "_" for c in Path(plugin.path or "").stem)
        sys.modules.pop(f"scararepro_plugin_{stem}_{plugin.sha256[:12]}", None)
    elif plugin.source == "module":
        sys.modules.pop(plugin.name, None)
    else:  # an entry point: ``module`` or ``module:attr``
        sys.modules.pop(plugin.spec.split(":")[0].strip(), None)
