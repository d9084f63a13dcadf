"""The ``bodies`` insertion: multi-sphere bodies at random positions and orientations,
with a size distribution, without overlaps::

    particles:
      - type: bodies
        material: coke
        template: {kind: builtin, name: adema_coke7}
        count: 60
        region: {shape: cylinder, center: [0, 0], radius: 0.07, z_min: 0.02, z_max: 0.4}
        size: {kind: normal, of: diameter, mean: 0.036, std: 0.0018, cap: 0.25}
        rigid: true            # false: a softening body (free sub-spheres + joint springs)
        orientation: random    # or template (all bodies as the template is given)
        velocity: [0, 0, -1]   # optional, every body [m/s]
        angular_velocity: [0, 0, 0]   # optional, every body, world frame [rad/s]
        max_attempts: 10000    # candidate placements per body before giving up

Why an insertion (and not only an operation): an insertion is the one place where
particles exist before the kernel checks the study, so the sub-spheres take part in the
time-step assessment (Rayleigh time of the smallest sub-sphere), the neighbour skin, the
inside-the-walls check and the material-pair check, and a study may consist of bodies
only. An insertion can only return spheres, though: it returns the member spheres and
records the bodies it made (:class:`BodyLayout`) on its own config object. The
``rigid_bodies`` operation (see :mod:`.operations`) turns rigid layouts into rigid bodies
when the simulation starts; the ``joint_springs`` bond joins the sub-spheres of softening
layouts. A study with rigid bodies therefore lists ``- type: rigid_bodies`` under
``operations``; without it the sub-spheres would stay loose spheres, and
``joint_springs`` refuses to start in that case.

Size: ``size`` draws each body's volume-equivalent diameter (or radius, per ``of``); the
template is scaled uniformly to it (sub-sphere radii and offsets alike). Without
``size`` the template is used as it is.

Placement: random sequential addition, largest body first. For each body, candidate
centres are drawn uniformly in the region shrunk by the body's bounding radius (so every
member lies in the region) with uniformly random orientations (Shoemake's quaternions);
a candidate is taken when none of its members overlaps a member placed before, a particle
inserted before, or a wall (``signed_distance(centre) >= radius``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal, NoReturn

import numba
import numpy as np
from pydantic import PrivateAttr

from granflow.bodies import BodyTemplate, quats_to_matrices, random_quaternions
from granflow.interfaces import Insertion, InsertionContext, ParticleBatch, PluginConfig
from granflow_insertion.common import PositiveInt, Vec3, inside_walls, material_index
from granflow_insertion.distributions import SizeDistribution
from granflow_insertion.random_fill import _free, _insert
from granflow_insertion.regions import Region

from .templates import TemplateConfig, describe_template

#: orientations and positions tried together in a body's first round (doubled every
#: round after, up to 256: most bodies of a loose fill fit at the first try)
CANDIDATES_FIRST_ROUND = 8
#: grid cells at most
MAX_CELLS = 2_000_000


@dataclass
class BodyLayout:
    """The bodies one ``bodies`` insertion made, in insertion order.

    Body b's members are particles ``first + member_start[b] .. + template.count - 1``
    of the state (``first`` is the number of particles inserted before this batch)."""

    location: str
    first: int
    template: BodyTemplate
    material: int
    rigid: bool
    scale: np.ndarray         # (nb,)
    position: np.ndarray      # (nb, 3) centre of mass
    quaternion: np.ndarray    # (nb, 4)
    member_start: np.ndarray  # (nb,) relative to first
    velocity: np.ndarray      # (nb, 3)
    angular_velocity: np.ndarray  # (nb, 3) world

    @property
    def count(self) -> int:
        return len(self.scale)

    def members(self, b: int) -> np.ndarray:
        s = self.first + int(self.member_start[b])
        return np.arange(s, s + self.template.count)


@numba.njit(cache=True)
def first_free(members, radii, ok, pos, rad, origin, inv_cell, dims, head, nxt):
    """Index of the first candidate (``members`` (c, k, 3)) whose k spheres overlap
    nothing in the grid and whose ``ok`` flag is set, else -1."""
    for c in range(members.shape[0]):
        if not ok[c]:
            continue
        free = True
        for k in range(members.shape[1]):
            if not _free(members[c, k], radii[k], pos, rad, origin, inv_cell, dims, head,
                         nxt):
                free = False
                break
        if free:
            return c
    return -1


def layouts(sim) -> list[tuple[int, BodyLayout]]:
    """(index in particles, layout) of every ``bodies`` insertion of the simulation."""
    out = []
    for i, cfg in enumerate(getattr(sim.study, "particles", [])):
        lay = getattr(cfg, "_layout", None)
        if isinstance(lay, BodyLayout):
            out.append((i, lay))
    return out


class BodiesInsertion(Insertion):
    summary = "multi-sphere bodies at random positions and orientations (rigid or softening)"

    class Config(PluginConfig):
        type: Literal["bodies"] = "bodies"
        material: str
        template: TemplateConfig
        count: PositiveInt
        region: Region
        size: SizeDistribution | None = None
        rigid: bool = True
        orientation: Literal["random", "template"] = "random"
        velocity: Vec3 | None = None
        angular_velocity: Vec3 | None = None
        max_attempts: PositiveInt = 10_000
        _layout: BodyLayout | None = PrivateAttr(default=None)

    def generate(self, ctx: InsertionContext) -> ParticleBatch:
        c = self.config
        material = material_index(ctx, c.material)
        try:
            template = c.template.build(ctx.study_dir)
        except ValueError as exc:
            raise ValueError(f"{ctx.location}.template: {exc}") from None
        d_v = template.volume_equivalent_diameter
        if c.size is None:
            scale = np.ones(c.count)
        else:
            scale = 2.0 * c.size.sample(ctx.rng, c.count) / d_v
        order = np.argsort(-scale, kind="stable")
        scale = scale[order]
        region = c.region
        bound = template.bounding_radius * scale
        if not region.fits(float(bound[0])):
            raise ValueError(f"{ctx.location}.region is too small for a body of bounding "
                             f"radius {bound[0]:g} m")
        k = template.count
        nb = c.count
        r_new = float(template.radii.max() * scale[0])
        lo, hi = region.bounds()

        ex = ctx.existing
        if ex is not None and len(ex) > 0:
            near = np.all((ex.position >= lo - (r_new + ex.radius[:, None]))
                          & (ex.position <= hi + (r_new + ex.radius[:, None])), axis=1)
            ex_pos, ex_rad = ex.position[near], ex.radius[near]
        else:
            ex_pos, ex_rad = np.zeros((0, 3)), np.zeros(0)
        r_other = max(r_new, float(ex_rad.max()) if len(ex_rad) else 0.0)
        extent = hi - lo
        cell = max(r_new + r_other, float(np.prod(extent) / MAX_CELLS) ** (1.0 / 3.0))
        dims = np.maximum(np.ceil(extent / cell), 1).astype(np.int64)
        while dims.prod() > MAX_CELLS:
            cell *= 1.1
            dims = np.maximum(np.ceil(extent / cell), 1).astype(np.int64)
        head = np.full(int(dims.prod()), -1, np.int64)
        total = len(ex_rad) + nb * k
        pos, rad = np.zeros((total, 3)), np.zeros(total)
        nxt = np.full(total, -1, np.int64)
        pos[: len(ex_rad)], rad[: len(ex_rad)] = ex_pos, ex_rad
        for j in range(len(ex_rad)):
            _insert(j, pos, lo, 1.0 / cell, dims, head, nxt)
        n = len(ex_rad)

        centre = np.zeros((nb, 3))
        quat = np.zeros((nb, 4))
        members_out = np.zeros((nb, k, 3))
        for b in range(nb):
            s = float(scale[b])
            radii = template.radii * s
            offsets = template.offsets * s
            placed = False
            attempts = 0
            per = CANDIDATES_FIRST_ROUND
            while attempts < c.max_attempts:
                m = min(per, c.max_attempts - attempts)
                per = min(2 * per, 256)
                attempts += m
                com = region.sample(ctx.rng, np.full(m, bound[b]))
                if c.orientation == "random":
                    q = random_quaternions(ctx.rng, m)
                else:
                    q = np.tile([1.0, 0.0, 0.0, 0.0], (m, 1))
                cand = np.ascontiguousarray(
                    com[:, None, :] + np.einsum("cij,kj->cki", quats_to_matrices(q), offsets))
                ok = inside_walls(ctx.walls, cand.reshape(-1, 3),
                                  np.tile(radii, m)).reshape(m, k).all(axis=1)
                hit = first_free(cand, radii, ok, pos, rad, lo, 1.0 / cell, dims, head, nxt)
                if hit >= 0:
                    centre[b], quat[b], members_out[b] = com[hit], q[hit], cand[hit]
                    for j in range(k):
                        pos[n], rad[n] = cand[hit, j], radii[j]
                        _insert(n, pos, lo, 1.0 / cell, dims, head, nxt)
                        n += 1
                    placed = True
                    break
            if not placed:
                self._jammed(ctx, b, nb)
        velocity = np.zeros((nb, 3)) if c.velocity is None else np.tile(c.velocity, (nb, 1))
        spin = (np.zeros((nb, 3)) if c.angular_velocity is None
                else np.tile(c.angular_velocity, (nb, 1)))
        self.config._layout = BodyLayout(
            location=ctx.location, first=len(ctx.existing), template=template,
            material=material, rigid=c.rigid, scale=scale, position=centre, quaternion=quat,
            member_start=np.arange(nb, dtype=np.int64) * k, velocity=velocity,
            angular_velocity=spin)
        radius = (template.radii[None, :] * scale[:, None]).ravel()
        # member velocities of the rigid motion v + w x r (the bodies set them again)
        r = members_out - centre[:, None, :]
        v = velocity[:, None, :] + np.cross(spin[:, None, :], r)
        return ParticleBatch(members_out.reshape(-1, 3), radius, np.full(nb * k, material),
                             v.reshape(-1, 3), np.repeat(spin, k, axis=0))

    def _jammed(self, ctx: InsertionContext, placed: int, total: int) -> NoReturn:
        raise ValueError(
            f"{ctx.location}: placed only {placed} of {total} bodies; body {placed} found "
            f"no free position in {self.config.max_attempts} attempts. Random sequential "
            f"addition of non-spherical bodies jams early; use a taller region or fewer "
            f"bodies")

    @staticmethod
    def describe(layout: BodyLayout) -> str:
        kind = "rigid" if layout.rigid else "softening"
        s = layout.scale
        return (f"{layout.location}: {layout.count} {kind} bodies of "
                f"{describe_template(layout.template)}; scale {s.min():.4g}..{s.max():.4g}")
