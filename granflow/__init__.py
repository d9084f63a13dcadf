"""granflow: a discrete-element framework for granular-process studies.

The kernel (this package) owns particle and wall data, neighbour search, the time loop,
the study model, output and the CLI. Every physical law is a plugin registered through
the ``granflow`` entry-point group (see :mod:`granflow.hooks`).
"""

__version__ = "0.1.0"
