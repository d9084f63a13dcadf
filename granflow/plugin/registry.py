"""Loading plugins and the registry they add their classes to.

Built-in plugins are found through the ``granflow`` entry-point group exactly like
third-party ones. Set ``GRANFLOW_DISABLE_PLUGINS=name1,name2`` (entry-point names) to
keep plugins from loading.
"""

from __future__ import annotations

import os
import typing
from dataclasses import dataclass, field
from functools import lru_cache

import pluggy

from granflow import hooks
from granflow.plugin.contracts import ContactLaw, Plugin, PluginConfig, RollingLaw
from granflow.plugin.kinds import BY_NAME

#: kind name -> base class a plugin of that kind must derive from (the kinds table of
#: granflow.plugin.kinds)
KINDS: dict[str, type[Plugin]] = {name: kind.base for name, kind in BY_NAME.items()}


#: the distribution that ships the built-in plugins
BUILTIN_DISTRIBUTION = "granflow"


class PluginError(Exception):
    """A plugin is malformed (raised while registering)."""


@dataclass
class RegisteredPlugin:
    cls: type[Plugin]
    kind: str
    name: str
    distribution: str
    version: str


@dataclass
class Registry:
    """Plugin classes by kind and ``type`` tag."""

    plugins: dict[str, dict[str, RegisteredPlugin]] = field(
        default_factory=lambda: {k: {} for k in KINDS})
    _current_dist: tuple[str, str] = ("unknown", "")

    def add(self, kind: str, cls: type[Plugin]) -> None:
        """Register ``cls`` as a plugin of ``kind``; checks it at once."""
        if kind not in KINDS:
            raise PluginError(f"unknown plugin kind {kind!r}; valid kinds: {', '.join(KINDS)}")
        base = KINDS[kind]
        if not (isinstance(cls, type) and issubclass(cls, base)):
            raise PluginError(f"{cls!r} registered as {kind!r} must subclass {base.__name__}")
        config = getattr(cls, "Config", None)
        if not (isinstance(config, type) and issubclass(config, PluginConfig)):
            raise PluginError(f"{cls.__name__}.Config must subclass granflow PluginConfig")
        type_field = config.model_fields.get("type")
        args = typing.get_args(type_field.annotation) if type_field else ()
        if type_field is None or len(args) != 1 or type_field.default != args[0]:
            raise PluginError(
                f"{cls.__name__}.Config needs `type: Literal[\"name\"] = \"name\"`")
        name = args[0]
        if issubclass(cls, (ContactLaw, RollingLaw)):
            try:  # history slots: known transforms, as many as history_width
                cls.check_history()
            except ValueError as exc:
                raise PluginError(str(exc)) from None
        if name in self.plugins[kind]:
            other = self.plugins[kind][name]
            raise PluginError(
                f"{kind} plugin {name!r} from {self._current_dist[0]} clashes with the one "
                f"from {other.distribution}")
        dist, version = self._current_dist
        self.plugins[kind][name] = RegisteredPlugin(cls, kind, name, dist, version)

    def get(self, kind: str, name: str) -> type[Plugin]:
        try:
            return self.plugins[kind][name].cls
        except KeyError:
            valid = ", ".join(sorted(self.plugins[kind])) or "none registered"
            raise PluginError(f"unknown {kind} type {name!r}; valid: {valid}") from None

    def configs(self, kind: str) -> list[type[PluginConfig]]:
        return [p.cls.Config for p in self.plugins[kind].values()]

    def all(self) -> list[RegisteredPlugin]:
        return [p for kind in self.plugins.values() for p in kind.values()]

    def only(self, distribution: str) -> Registry:
        """A registry with the plugins of one distribution (``BUILTIN_DISTRIBUTION``: the
        built-ins, whose study schema is the committed one)."""
        out = Registry()
        for p in self.all():
            if p.distribution == distribution:
                out.plugins[p.kind][p.name] = p
        return out

    def find(self, name: str) -> list[RegisteredPlugin]:
        """The plugins of any kind whose ``type`` tag is ``name``."""
        return [kind[name] for kind in self.plugins.values() if name in kind]


def summary_of(cls: type[Plugin]) -> str:
    """One line about a plugin: its ``summary``, else the first line of its docstring."""
    if cls.summary:
        return cls.summary
    doc = cls.__dict__.get("__doc__") or ""
    lines = [line.strip() for line in doc.strip().splitlines()]
    return lines[0] if lines else ""


def _distribution_of(plugin: object, distinfo: list) -> tuple[str, str]:
    for plug, dist in distinfo:
        if plug is plugin:
            return dist.metadata["name"], dist.version
    return "unknown", ""


@lru_cache(maxsize=1)
def load_registry() -> Registry:
    """Load every plugin of the ``granflow`` entry-point group once per process."""
    pm = pluggy.PluginManager("granflow")
    pm.add_hookspecs(hooks.GranflowSpecs)
    blocked = [b.strip() for b in os.environ.get("GRANFLOW_DISABLE_PLUGINS", "").split(",")]
    for name in blocked:
        if name:
            pm.set_blocked(name)
    pm.load_setuptools_entrypoints("granflow")
    pm.check_pending()
    registry = Registry()
    distinfo = pm.list_plugin_distinfo()
    # pluggy keeps plugins in a set: sort them so listings and schemas are stable
    plugins = sorted(pm.get_plugins(), key=lambda p: pm.get_name(p) or "")
    for plugin in plugins:
        registry._current_dist = _distribution_of(plugin, distinfo)
        impl = getattr(plugin, "granflow_register", None)
        if impl is not None:
            impl(registry=registry)
    registry._current_dist = ("unknown", "")
    return registry
