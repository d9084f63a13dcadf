"""Geometry shared by the kernel and the plugins: regions and mass properties."""
