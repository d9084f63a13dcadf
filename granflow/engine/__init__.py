"""The time loop and what it advances: the simulation, particle state, materials,
time step, integration, rigid bodies and checkpoints."""
