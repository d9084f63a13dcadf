"""The stable façade third-party plugins import: the plugin contracts.

Everything here is defined in :mod:`granflow.plugin.contracts` (the contracts, with their
documentation) and re-exported under this name, which plugins have imported from the
start; the kernel may move its modules, this name stays.
"""

from granflow.plugin.contracts import (
    Analysis,
    AnalysisConfig,
    Bond,
    ContactLaw,
    ContactList,
    DragLaw,
    FluidSolver,
    GasAtParticles,
    HistorySlot,
    Insertion,
    InsertionContext,
    Integrator,
    Operation,
    OutputDeclaration,
    OutputDimension,
    OutputVariable,
    ParticleBatch,
    ParticleView,
    PlannedParticles,
    Plugin,
    PluginConfig,
    RollingLaw,
    Rows,
    SimulationSurface,
    Wall,
    WallContacts,
    vector_slots,
)

__all__ = [
    "Analysis", "AnalysisConfig", "Integrator", "ParticleView", "SimulationSurface",
    "Bond", "ContactLaw", "ContactList", "DragLaw", "FluidSolver", "GasAtParticles",
    "HistorySlot", "Insertion", "InsertionContext", "Operation",
    "OutputDeclaration", "OutputDimension", "OutputVariable", "ParticleBatch",
    "PlannedParticles", "Plugin", "PluginConfig", "RollingLaw", "Rows", "Wall",
    "WallContacts", "vector_slots",
]
