"""Looking at results: plots (``granflow plot``), VTK export for ParaView (``granflow export
vtk``) and a self-contained 3-D viewer page (``granflow view``).

All three read a trajectory through :class:`granflow.viz.trajectory.Trajectory`, which
gives each frame's particles with every per-particle variable of the file, and the walls
rebuilt from the study text the file holds.
"""
