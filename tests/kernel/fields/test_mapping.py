"""The particle <-> grid mapping: kernels against numpy oracles, the divided volumes
against the exact volume of a spherical cap, conservation of solid volume and of momentum
(to rounding), the smoothing's variance, and the cell-size errors."""

from __future__ import annotations

import math

import numpy as np
import pytest

from granflow.fields import mapping_kernels as mk
from granflow.fields.grid import CellGrid
from granflow.fields.mapping import ParticleMapping


def _grid(shape=(6, 5, 4), periodic=(False, False, False)):
    return CellGrid((0.0, 0.0, 0.0), (0.06, 0.05, 0.04), shape, periodic)


def _particles(rng, n, grid, radius=0.003, margin=0.0032):
    pos = rng.uniform(grid.lower + margin, grid.upper - margin, (n, 3))
    r = np.full(n, radius) * rng.uniform(0.7, 1.0, n)
    return np.ascontiguousarray(pos), r


def _oracle_cell(points, grid):
    idx = np.floor((points - grid.lower) / grid.spacing).astype(np.int64)
    for a in range(3):
        if grid.periodic[a]:
            idx[:, a] %= grid.shape[a]
    ok = ((idx >= 0) & (idx < np.array(grid.shape))).all(axis=1)
    flat = (idx[:, 0] * grid.shape[1] + idx[:, 1]) * grid.shape[2] + idx[:, 2]
    return np.where(ok, flat, -1)


def test_centroid_cells_match_oracle_with_periodic_wrap():
    grid = _grid(periodic=(True, False, False))
    rng = np.random.default_rng(1)
    pos = rng.uniform(-0.05, 0.1, (500, 3))
    pos[:, 1:] = rng.uniform(0.0, 0.04, (500, 2))
    cells = np.zeros(500, np.int64)
    outside = mk.centroid_cells(500, np.ascontiguousarray(pos), grid.lower, 1 / grid.spacing,
                                np.array(grid.shape), grid.periodic, cells)
    expected = _oracle_cell(pos, grid)
    np.testing.assert_array_equal(cells, expected)
    assert outside == int((expected < 0).sum())


@pytest.mark.parametrize("shape, periodic", [
    ((6, 5, 4), (False, False, False)),
    ((6, 1, 4), (False, True, False)),  # a periodic axis one cell long, as Adema's slot
])
def test_divided_cells_match_oracle(shape, periodic):
    """The kernel's counts (from sorted coordinates and pair tables where a sphere is cut
    along one or two axes, the points sorted where along three) against sorting every
    sample point into its cell."""
    grid = _grid(shape=shape, periodic=periodic)
    rng = np.random.default_rng(2)
    pos, r = _particles(rng, 200, grid)
    m = ParticleMapping(grid, "divided")
    m.update(200, pos, r)
    unit = mk.unit_ball_points()
    for i in range(200):
        cells = _oracle_cell(pos[i] + r[i] * unit, grid)
        uniq, counts = np.unique(cells, return_counts=True)
        got = {int(c): w for c, w in zip(m.cells[i], m.weights[i], strict=True) if c >= 0}
        assert set(got) == set(uniq.tolist())
        for c, k in zip(uniq, counts, strict=True):
            assert got[int(c)] == pytest.approx(k / len(unit), abs=1e-14)


def test_deposit_and_gather_match_oracle():
    grid = _grid()
    rng = np.random.default_rng(3)
    pos, r = _particles(rng, 300, grid)
    m = ParticleMapping(grid, "divided")
    m.update(300, pos, r)
    values = rng.normal(size=(300, 3))
    out = np.zeros((grid.n_cells, 3))
    mk.deposit(300, m.cells, m.weights, values, out)
    oracle = np.zeros_like(out)
    for i in range(300):
        for c, w in zip(m.cells[i], m.weights[i], strict=True):
            if c >= 0:
                oracle[c] += w * values[i]
    np.testing.assert_allclose(out, oracle, rtol=0, atol=1e-13)
    cell_values = rng.normal(size=(grid.n_cells, 3))
    got = m.gather(300, cell_values)
    expected = np.array([sum(w * cell_values[c] for c, w in zip(m.cells[i], m.weights[i],
                                                                 strict=True) if c >= 0)
                         for i in range(300)])
    np.testing.assert_allclose(got, expected, rtol=0, atol=1e-13)


@pytest.mark.parametrize("offset", [-0.8, -0.45, 0.0, 0.3, 0.7, 0.95])
def test_divided_volume_of_a_sphere_cut_by_a_face(offset):
    """A sphere whose centre is ``offset`` radii from a cell face: the cell beyond the
    face gets the cap, pi t^2 (3 r - t) / 3 with t = r - offset r; the sample points give
    it to 1.2 % of the sphere's volume."""
    grid = CellGrid((0.0, 0.0, 0.0), (0.04, 0.02, 0.02), (2, 1, 1))
    r = 0.004
    pos = np.array([[0.02 - offset * r, 0.01, 0.01]])
    m = ParticleMapping(grid, "divided")
    m.update(1, pos, np.array([r]))
    upper_cell = 1 * 1 * 1  # ix = 1
    got = sum(w for c, w in zip(m.cells[0], m.weights[0], strict=True) if c == upper_cell)
    t = r * (1.0 - offset)
    exact = math.pi * t * t * (3 * r - t) / 3 / (4 / 3 * math.pi * r**3)
    assert got == pytest.approx(exact, abs=0.012)


@pytest.mark.parametrize("method", ["centroid", "divided", "smoothed"])
def test_solid_volume_is_conserved(method):
    grid = _grid(shape=(2, 2, 2)) if method == "centroid" else _grid()
    rng = np.random.default_rng(4)
    pos, r = _particles(rng, 150, grid, radius=0.002, margin=0.0021)
    m = ParticleMapping(grid, method, smoothing_length=0.008)
    m.update(150, pos, r)
    eps = m.void_fraction(150, r)
    solid = ((1.0 - eps) * grid.cell_volume).sum()
    assert solid == pytest.approx((4 / 3 * math.pi * r**3).sum(), rel=1e-12)


@pytest.mark.parametrize("method", ["centroid", "divided", "smoothed"])
def test_momentum_sink_conserves_momentum(method):
    """What the particles receive, the gas loses: the fluid forces deposited with minus
    sign sum with the particle forces to rounding (1e-15 of their magnitude)."""
    grid = _grid(shape=(2, 2, 2)) if method == "centroid" else _grid(periodic=(True, True, False))
    rng = np.random.default_rng(5)
    pos, r = _particles(rng, 400, grid, radius=0.002, margin=0.0021)
    pos[:, 0] = rng.uniform(-0.01, 0.07, 400)  # across the periodic faces too
    if method == "centroid":
        pos[:, 0] = np.clip(pos[:, 0], 0.001, 0.059)
    m = ParticleMapping(grid, method, smoothing_length=0.01)
    m.update(400, pos, r)
    force = rng.normal(size=(400, 3)) * 1e-3
    sink = np.zeros((grid.n_cells, 3))
    m.deposit(400, -force, sink)
    total = sink.sum(axis=0) + force.sum(axis=0)
    assert np.abs(total).max() <= 1e-15 * np.abs(force).sum()


def test_smoothing_spreads_with_the_stated_variance():
    """On an open periodic grid a point source spreads to variance smoothing_length^2
    along each axis, exactly (the walk adds 2 dtau per step), and keeps its sum."""
    grid = CellGrid((0.0, 0.0, 0.0), (0.4, 0.4, 0.4), (40, 40, 40), (True, True, True))
    sigma = 0.03
    m = ParticleMapping(grid, "smoothed", smoothing_length=sigma)
    f = np.zeros((grid.n_cells, 1))
    centre = (20 * 40 + 20) * 40 + 20
    f[centre] = 1.0
    g = m.smooth(f).reshape(40, 40, 40)
    assert g.sum() == pytest.approx(1.0, rel=1e-13)
    x = (np.arange(40) - 20) * 0.01
    for axis in range(3):
        marginal = g.sum(axis=tuple(a for a in range(3) if a != axis))
        assert (marginal * x**2).sum() == pytest.approx(sigma**2, rel=1e-9)


def test_smoothing_keeps_sums_next_to_walls():
    grid = _grid()
    grid.open_fraction[:, :, 0] = 0.0  # a closed layer: no flux into it
    m = ParticleMapping(grid, "smoothed", smoothing_length=0.02)
    rng = np.random.default_rng(6)
    f = rng.uniform(size=(grid.n_cells, 2))
    f.reshape(*grid.shape, 2)[:, :, 0] = 0.0
    g = m.smooth(f)
    np.testing.assert_allclose(g.sum(axis=0), f.sum(axis=0), rtol=1e-13)
    assert not g.reshape(*grid.shape, 2)[:, :, 0].any()


def test_cells_too_small_for_the_mapping_are_refused():
    grid = _grid()  # 10 mm cells
    with pytest.raises(ValueError, match="centroid needs cells at least 3 particle "
                                         "diameters wide.*0.01 m.*0.005 m"):
        ParticleMapping(grid, "centroid").check_cell_size(0.005)
    with pytest.raises(ValueError, match="divided needs cells at least one particle"):
        ParticleMapping(grid, "divided").check_cell_size(0.012)
    with pytest.raises(ValueError, match="smoothing_length"):
        ParticleMapping(grid, "smoothed").check_cell_size(0.005)
    ParticleMapping(grid, "divided").check_cell_size(0.006)
    ParticleMapping(grid, "smoothed", smoothing_length=0.01).check_cell_size(0.006)


def test_a_particle_outside_the_grid_is_an_error():
    grid = _grid()
    m = ParticleMapping(grid, "divided")
    with pytest.raises(ValueError, match="centre.* outside the grid.*particle 1"):
        m.update(2, np.array([[0.03, 0.02, 0.02], [0.03, 0.02, 0.0401]]),
                 np.array([0.002, 0.002]))


def test_a_sphere_pressed_into_the_grids_face_stays_in_its_face_cell():
    """A sphere overlapping a wall on the grid's face by 10 % of its radius: the part
    beyond the face counts in the cell at the face, so its whole volume is mapped."""
    grid = _grid()
    m = ParticleMapping(grid, "divided")
    m.update(1, np.array([[0.015, 0.015, 0.0018]]), np.array([0.002]))
    assert m.weights[0].sum() == pytest.approx(1.0, rel=1e-14)
    assert {int(c) for c in m.cells[0] if c >= 0} == {(1 * 5 + 1) * 4 + 0}


def _smooth_oracle(grid, values, steps, dtau):
    """The diffusion written with numpy rolls (the kernel's oracle)."""
    f = values.reshape(*grid.shape, -1).copy()
    open_cell = grid.open_fraction > 0.0
    for _ in range(steps):
        change = np.zeros_like(f)
        for a in range(3):
            if grid.shape[a] == 1:
                continue
            kappa = dtau / grid.spacing[a] ** 2
            upper = np.roll(f, -1, axis=a)
            both_open = open_cell & np.roll(open_cell, -1, axis=a)
            if not grid.periodic[a]:
                edge = [slice(None)] * 3
                edge[a] = -1
                both_open[tuple(edge)] = False
            flux = kappa * (f - upper) * both_open[..., None]
            change -= flux
            change += np.roll(flux, 1, axis=a)
        f += change
    return f.reshape(values.shape)


@pytest.mark.parametrize("periodic", [(False, False, False), (True, False, True)])
def test_diffusion_kernel_matches_oracle(periodic):
    grid = _grid(periodic=periodic)
    grid.open_fraction[2, :, 1] = 0.0
    m = ParticleMapping(grid, "smoothed", smoothing_length=0.015)
    rng = np.random.default_rng(8)
    f = rng.uniform(size=(grid.n_cells, 3))
    steps, dtau = m.smoothing_steps()
    np.testing.assert_allclose(m.smooth(f), _smooth_oracle(grid, f, steps, dtau),
                               rtol=0, atol=1e-14)


def _diffusion_loop_oracle(grid, values, steps, dtau):
    """The diffusion as plain-Python loops over the faces, axis by axis (lower cells in
    (i, j, m) order, a periodic axis's wrapped face last): the kernel's operations in its
    order, so its results must match bit for bit."""
    nx, ny, nz = grid.shape
    w = values.shape[1]
    f = values.reshape(nx, ny, nz, w).tolist()
    open_cell = (grid.open_fraction > 0.0).tolist()
    for _ in range(steps):
        change = [[[[0.0] * w for _ in range(nz)] for _ in range(ny)] for _ in range(nx)]
        for a in range(3):
            n = grid.shape[a]
            if n == 1:
                continue
            k = float(dtau / grid.spacing[a] ** 2)
            for i in range(nx):
                for j in range(ny):
                    for m in range(nz):
                        if (i, j, m)[a] == n - 1 and not grid.periodic[a]:
                            continue
                        up = [i, j, m]
                        up[a] = (up[a] + 1) % n
                        ui, uj, um = up
                        if not (open_cell[i][j][m] and open_cell[ui][uj][um]):
                            continue
                        for c in range(w):
                            flux = k * (f[i][j][m][c] - f[ui][uj][um][c])
                            change[i][j][m][c] -= flux
                            change[ui][uj][um][c] += flux
        for i in range(nx):
            for j in range(ny):
                for m in range(nz):
                    for c in range(w):
                        f[i][j][m][c] += change[i][j][m][c]
    return np.array(f).reshape(values.shape)


@pytest.mark.parametrize("shape, periodic", [
    ((6, 5, 4), (False, False, False)),
    ((6, 5, 4), (True, False, True)),
    ((6, 1, 4), (False, True, False)),
    ((2, 3, 1), (True, True, True)),  # two cells along a periodic axis: both faces meet them
])
def test_diffusion_kernel_matches_the_plain_loop_bit_for_bit(shape, periodic):
    grid = _grid(shape=shape, periodic=periodic)
    grid.open_fraction[1, 0, 0] = 0.0
    m = ParticleMapping(grid, "smoothed", smoothing_length=0.015)
    f = np.random.default_rng(9).uniform(size=(grid.n_cells, 2))
    steps, dtau = m.smoothing_steps()
    np.testing.assert_array_equal(m.smooth(f), _diffusion_loop_oracle(grid, f, steps, dtau))


def _void_fraction_oracle(grid, solid, min_void_fraction):
    """The void fraction from the cells' solid volume (n_cells,) in numpy."""
    open_volume = grid.open_fraction.ravel() * grid.cell_volume
    eps = np.ones(grid.n_cells)
    has_gas = open_volume > 0.0
    eps[has_gas] = 1.0 - solid[has_gas] / open_volume[has_gas]
    low = eps < min_void_fraction
    eps[low] = min_void_fraction
    return eps, int(low.sum())


def test_void_fractions_kernel_matches_oracle():
    """Partly open, closed and over-packed cells: the kernel's division and clipping
    against numpy, bit for bit, and the count of raised cells."""
    grid = _grid()
    rng = np.random.default_rng(10)
    grid.open_fraction[...] = rng.choice([0.0, 0.25, 1.0], size=grid.shape)
    solid = rng.uniform(0.0, 1.2, grid.n_cells) * grid.cell_volume * grid.open_fraction.ravel()
    eps = np.empty(grid.n_cells)
    clipped = mk.void_fractions(solid, grid.open_fraction.ravel(), grid.cell_volume, 0.05, eps)
    expected, expected_clipped = _void_fraction_oracle(grid, solid, 0.05)
    np.testing.assert_array_equal(eps, expected)
    assert clipped == expected_clipped > 0


@pytest.mark.parametrize("method", ["centroid", "divided", "smoothed"])
def test_one_pass_transfers_equal_deposit_then_smooth_bit_for_bit(method):
    """deposit and void_fraction (one kernel call each, with kept work arrays) give the
    bits of the separate passes: the deposit on zeros, the smoothing (``smooth``), the sum
    into ``out`` and the numpy void fraction; called again, with fewer particles, other
    widths in between and a cell closed after the mapping was made, they still do."""
    grid = _grid(shape=(2, 2, 2)) if method == "centroid" else _grid(periodic=(True, False, False))
    rng = np.random.default_rng(11)
    m = ParticleMapping(grid, method, smoothing_length=0.01, min_void_fraction=0.6)

    def separate(n, values, out):
        add = np.zeros_like(out)
        mk.deposit(n, m.cells, m.weights, values, add)
        if method == "smoothed":
            add = m.smooth(add)
        return out + add

    for n in (300, 120):
        pos, r = _particles(rng, n, grid, radius=0.002, margin=0.0021)
        m.update(n, pos, r)
        for width in (4, 1, 3):
            values = rng.normal(size=(n, width))
            start = rng.normal(size=(grid.n_cells, width))
            out = start.copy()
            m.deposit(n, values, out)
            np.testing.assert_array_equal(out, separate(n, values, start))
        solid = separate(n, (4.0 / 3.0 * math.pi) * r[:, None] ** 3,
                         np.zeros((grid.n_cells, 1)))[:, 0]
        expected, clipped = _void_fraction_oracle(grid, solid, m.min_void_fraction)
        np.testing.assert_array_equal(m.void_fraction(n, r).ravel(), expected)
        assert m.clipped_cells == clipped
        grid.open_fraction[0, 0, 0] = 0.0
