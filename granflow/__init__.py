"""granflow: a discrete-element framework for granular-process studies.

The kernel (this package) owns particle and wall data, neighbour search, the time loop,
the study model, output and the CLI. Every physical law is a plugin registered through
the ``granflow`` entry-point group (see :mod:`granflow.hooks`).
"""

import os
import sys

# Prefer OpenMP for numba's parallel loops: a step launches several short parallel
# kernels, and measured on a 2-core machine a launch between serial work costs about
# 5 us with OpenMP against about 100 us with TBB and 200 us with numba's workqueue
# (with TBB memory was also seen to grow ~7 kB a call). A user's own setting wins.
if "NUMBA_THREADING_LAYER_PRIORITY" not in os.environ:
    os.environ["NUMBA_THREADING_LAYER_PRIORITY"] = "omp tbb workqueue"
    if "numba" in sys.modules:  # numba has already read its config: tell it directly
        sys.modules["numba"].config.THREADING_LAYER_PRIORITY = ["omp", "tbb", "workqueue"]
# The contact-law kernels run on Python threads (granflow.contact.parallel); OpenMP workers that
# spin after a parallel loop would steal their cores, so let them sleep instead.
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

# before any kernel is defined: cached kernels compile again when granflow's source
# changes, not only when their own file does (see granflow.plugin.kernel_cache)
from granflow.plugin import kernel_cache as _kernel_cache  # noqa: E402

_kernel_cache.install()

__version__ = "0.1.0"
