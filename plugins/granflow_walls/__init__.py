"""Built-in walls: plane, box, cylinder, cone (frustum) and STL triangle mesh.

Every wall finds its particle contacts with one numba kernel (see ``_common.emit`` for
what each contact holds) and registers through the ``granflow`` entry-point group like a
third-party plugin would.
"""

from granflow.geometry.stl import read_stl
from granflow.hooks import hookimpl

from .axisymmetric import ConeWall, CylinderWall
from .mesh import MeshWall
from .planes import BoxWall, PlaneWall

__all__ = ["BoxWall", "ConeWall", "CylinderWall", "MeshWall", "PlaneWall", "read_stl"]


@hookimpl
def granflow_register(registry) -> None:
    for cls in (PlaneWall, BoxWall, CylinderWall, ConeWall, MeshWall):
        registry.add("wall", cls)
