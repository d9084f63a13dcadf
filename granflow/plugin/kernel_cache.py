"""Compile cached kernels again when granflow's source changes.

numba's on-disk cache (``@numba.njit(cache=True)``) keys a compiled function by the
source of its own file only. A kernel that inlines functions of another module -- every
contact law inlines :mod:`granflow.contact.batch` and the shared tangential spring --
stays cached after that module changes and then runs the old code without a word: an
edit to the batch gather, or an upgrade of granflow under a third-party law, would not
reach the law's kernel until its own file changed.

:func:`install` (called when granflow is imported, before any kernel is defined) puts a
cache locator in front of numba's own. For a function defined in granflow's kernel
package, in one of the plugin packages granflow registers itself, or in any file that
imports granflow, it adds a digest of all those granflow sources to the freshness stamp
numba stores with the cache: change any of them and those kernels compile again on
their next call. Other functions keep numba's behaviour. If numba's cache machinery is
not where this expects it (its internals are not a public API), nothing is installed
and numba's own behaviour applies.
"""

from __future__ import annotations

import functools
import hashlib
import importlib.metadata
import importlib.util
from pathlib import Path
from typing import Any

#: the entry-point group granflow's plugins register under (see granflow.hooks)
_GROUP = "granflow"


@functools.lru_cache(maxsize=1)
def source_files() -> tuple[Path, ...]:
    """granflow's own Python sources: the kernel package and the plugin packages that the
    granflow distribution registers itself (found without importing them)."""
    roots = {Path(__file__).resolve().parent.parent}  # the granflow package
    try:
        points = importlib.metadata.entry_points(group=_GROUP)
    except Exception:  # metadata unreadable: the kernel package alone
        points = ()
    for point in points:
        dist = getattr(point, "dist", None)
        if dist is None or dist.name != "granflow":
            continue
        top = point.value.split(":")[0].split(".")[0]
        spec = importlib.util.find_spec(top)
        if spec is not None and spec.submodule_search_locations:
            roots.update(Path(p).resolve() for p in spec.submodule_search_locations)
    return tuple(sorted(f for root in roots for f in root.rglob("*.py")))


@functools.lru_cache(maxsize=1)
def source_digest() -> str:
    """SHA-256 over the names and contents of :func:`source_files` (once a process)."""
    h = hashlib.sha256()
    for f in source_files():
        h.update(str(f.name).encode())
        h.update(f.read_bytes())
    return h.hexdigest()


@functools.cache
def depends_on_granflow(py_file: str) -> bool:
    """Is ``py_file`` one of granflow's sources, or a file that imports granflow?"""
    path = Path(py_file).resolve()
    if path in source_files():
        return True
    try:
        text = path.read_text(errors="replace")
    except OSError:
        return False
    return "import granflow" in text or "from granflow" in text


class GranflowSourceLocator:
    """Wraps the locator numba would have used and extends its freshness stamp with
    :func:`source_digest`; everything else is the wrapped locator's."""

    #: numba's locator classes, in numba's order (set by :func:`install`)
    inner_classes: tuple[type, ...] = ()

    def __init__(self, inner: Any) -> None:
        self._inner = inner

    def __getattr__(self, name: str) -> Any:
        return getattr(self._inner, name)

    def get_source_stamp(self) -> Any:
        return (self._inner.get_source_stamp(), "granflow sources", source_digest())

    @classmethod
    def from_function(cls, py_func: Any, py_file: str) -> GranflowSourceLocator | None:
        if not depends_on_granflow(py_file):
            return None  # numba's own locators take it
        for inner_cls in cls.inner_classes:
            inner = inner_cls.from_function(py_func, py_file)
            if inner is not None:
                return cls(inner)
        return None


def install() -> bool:
    """Put :class:`GranflowSourceLocator` first in numba's locator list (idempotent);
    returns whether it is installed."""
    try:
        from numba.core import caching
    except ImportError:
        return False
    impl = getattr(caching, "CacheImpl", None) or getattr(caching, "_CacheImpl", None)
    classes = getattr(impl, "_locator_classes", None)
    if not isinstance(classes, list):
        return False
    if GranflowSourceLocator not in classes:
        GranflowSourceLocator.inner_classes = tuple(classes)
        classes.insert(0, GranflowSourceLocator)
    return True
