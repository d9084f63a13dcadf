"""Plugin hook specifications.

A plugin is any module or object carrying ``@hookimpl`` functions, registered through the
``granflow`` entry-point group::

    [project.entry-points.granflow]
    my_laws = "my_package.plugin"

Each hook receives a :class:`granflow.plugin.registry.Registry`; the plugin calls
``registry.add(kind, PluginClass)``. The registry checks what is added at the moment it is
added (unique ``type`` tag, right base class, a pydantic ``Config`` with a ``type`` literal).
"""

from __future__ import annotations

import pluggy

hookspec = pluggy.HookspecMarker("granflow")
hookimpl = pluggy.HookimplMarker("granflow")


class GranflowSpecs:
    """The hooks granflow calls while loading plugins."""

    @hookspec
    def granflow_register(self, registry) -> None:
        """Register plugin classes: ``registry.add("contact", HertzMindlin)``.

        Valid kinds are listed in :data:`granflow.plugin.registry.KINDS`: ``contact`` (a
        :class:`~granflow.interfaces.ContactLaw`), ``rolling`` (a
        :class:`~granflow.interfaces.RollingLaw`), ``wall`` (a
        :class:`~granflow.interfaces.Wall`), ``insertion`` (a
        :class:`~granflow.interfaces.Insertion`), ``bond`` (a
        :class:`~granflow.interfaces.Bond`) and ``operation`` (a
        :class:`~granflow.interfaces.Operation`: movers, outlets, analyses, drag ...).
        """
