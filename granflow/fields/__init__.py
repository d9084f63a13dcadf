"""Eulerian field data: a uniform Cartesian grid of cells holding gas fields
(:mod:`granflow.fields.grid`), and the mapping between particles and cells
(:mod:`granflow.fields.mapping`, kernels in :mod:`granflow.fields.mapping_kernels`)."""
