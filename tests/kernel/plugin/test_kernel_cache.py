"""Cached kernels are compiled again when granflow's source changes (granflow.plugin.kernel_cache).

numba keys its on-disk cache by the function's own file; a contact law's kernel inlines
granflow.contact.batch, so without the extended stamp an edit there (or an upgrade of
granflow under a third-party law) would leave the law running old code.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap

from granflow.plugin import kernel_cache


def test_granflow_kernels_use_the_extended_stamp(monkeypatch):
    from granflow.contact.batch import touching_pairs
    from granflow_contact_laws.hertz_mindlin import hertz_mindlin_pair_kernel

    for kernel in (touching_pairs, hertz_mindlin_pair_kernel):
        locator = kernel._cache._impl._locator
        assert isinstance(locator, kernel_cache.GranflowSourceLocator)
        stamp = locator.get_source_stamp()
        assert stamp[-1] == kernel_cache.source_digest()
        monkeypatch.setattr(kernel_cache, "source_digest", lambda: "another digest")
        assert locator.get_source_stamp() != stamp
        monkeypatch.undo()


def test_sources_cover_the_kernel_and_the_builtin_plugins():
    names = {(f.parent.name, f.name) for f in kernel_cache.source_files()}
    assert ("contact", "batch.py") in names  # the kernel's subpackages too
    assert ("granflow", "interfaces.py") in names
    assert ("granflow_contact_laws", "tangential.py") in names
    assert ("granflow_contact_laws", "hertz_mindlin.py") in names


def test_a_third_party_kernel_compiles_again_when_granflow_changes(tmp_path):
    """End to end with numba's real cache: a cached kernel in a file that imports granflow
    loads from the cache on a second run, and compiles again once the digest of granflow's
    sources differs (standing in for an edit or an upgrade)."""
    (tmp_path / "third_party_law.py").write_text(textwrap.dedent("""
        import numba
        import granflow  # noqa: F401

        @numba.njit(cache=True)
        def kernel(x):
            return 2.0 * x
    """))
    script = textwrap.dedent("""
        import json, sys
        import granflow.plugin.kernel_cache as kc
        if sys.argv[1] == "changed":
            kc.source_digest = lambda: "granflow after an edit"
        import third_party_law
        third_party_law.kernel(1.0)
        print(json.dumps(sum(third_party_law.kernel.stats.cache_hits.values())))
    """)
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "cache"),
               PYTHONPATH=os.pathsep.join([str(tmp_path), os.environ.get("PYTHONPATH", "")]))

    def cache_hits(mode: str) -> int:
        out = subprocess.run([sys.executable, "-c", script, mode], env=env, cwd=tmp_path,
                             capture_output=True, text=True, check=True)
        return json.loads(out.stdout.strip().splitlines()[-1])

    assert cache_hits("same") == 0  # first run: compiled and stored
    assert cache_hits("same") == 1  # loaded from the cache
    assert cache_hits("changed") == 0  # granflow's sources differ: compiled again
    assert cache_hits("changed") == 1
    assert cache_hits("same") == 0  # and back
