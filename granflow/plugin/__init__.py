"""The plugin system: the contracts plugins implement, the registry and the kinds,
triggers and values for plugin configs, and the kernel cache."""
