"""Built-in granflow plugin package (its plugins are registered as they are written)."""

from granflow.hooks import hookimpl


@hookimpl
def granflow_register(registry):
    """Nothing registered yet."""
