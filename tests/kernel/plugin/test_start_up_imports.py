"""Loading the CLI and every built-in plugin imports none of the heavy libraries that
only some studies use (scipy's solvers and trees, pyamg, xarray, matplotlib): each is
imported where it is used, so a run that needs none of them does not wait for them."""

import subprocess
import sys

#: imported by the plugin or command that uses them, never at start-up
HEAVY = ("scipy.sparse", "scipy.spatial", "scipy.ndimage", "scipy.linalg", "scipy.special",
         "scipy.optimize", "scipy.integrate", "pyamg", "xarray", "matplotlib")


def test_cli_and_plugins_load_without_the_heavy_libraries():
    script = (
        "import sys\n"
        "import granflow.cli\n"
        "from granflow.plugin.registry import load_registry\n"
        "load_registry()\n"
        f"heavy = {HEAVY!r}\n"
        "print(' '.join(sorted(m for m in sys.modules if m.startswith(heavy))))\n")
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                          check=True)
    imported = done.stdout.split()
    assert imported == [], f"imported at start-up: {imported}"
