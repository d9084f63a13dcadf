"""Batched pair loops for contact-law kernels: find the touching pairs, then evaluate the
law on short batches that the compiler turns into SIMD code.

A neighbour list holds about twice as many pairs as touch (the skin), and whether a pair
touches is close to a coin toss, so a loop that tests and computes in one pass pays a
branch misprediction on most pairs and cannot use vector instructions. Splitting it
measured 1.5x faster on the dense P1 bed (19,360 spheres, 82,000 listed pairs, 47,000
touching; one core): 2.8 ms -> 1.9 ms per call of the Hertz-Mindlin kernel, and unsigned
indices (below) took it to 1.6 ms, of which finding the touching pairs took 0.31,
gathering 0.37, the vector loop 0.46 and adding the forces to the particles 0.39 (quiet
machine). The batched walk, the partners' prefetch and the parameters filled once
(below) then took the kernel to 0.81 of that two-pass kernel in the same process (2.02
against 2.50 ms, loaded 2-core machine, ``python benchmarks/p1_dense_parts.py``, 30
rounds): the batched walk 0.54 ms, the rest of the gather 0.70 (with the prefetches),
the vector loop 0.24, the scatter 0.55; the two-pass kernel's walk 0.47, gather 0.90,
vector loop 0.24, scatter 0.90.

1. :func:`walk_batch` walks the neighbour rows from where the last batch ended until it
   has found :data:`BATCH` touching pairs: it writes their indices, their centre distance
   vector, radii and history into a structure-of-arrays scratch ``a``
   (``a[FIELD * BATCH + b]``) without branching (every pair is written into the next
   free slot, which advances only when it touches), and sets ``fn_out``/``kn_out`` and
   the history of every pair it passes to zero.
2. :func:`gather_rest` copies the rest of what the law needs (velocities, masses,
   parameters) into ``a``, the law's batch function computes the forces of the batch
   from ``a`` into ``o`` in a loop with no calls and no stores but to ``o`` (so it
   vectorises: branches must be written as conditional expressions and the kernel
   compiled with ``error_model="numpy"``), and :func:`scatter` adds them to the
   particles and stores the new history, ``fn_out``, ``kn_out`` and the deepest contact.

Walking a batch at a time, rather than finding every touching pair of the list first
(:func:`touching_pairs`, then :func:`gather` batch by batch: what the fused energy
ledger's kernels still do), reads each partner's position and each pair's history once,
and the scatter writes history, ``fn_out`` and ``kn_out`` while the walk's lines are still
in the cache: bit-identical forces, and the kernel 9 % faster on the dense P1 bed
(``python benchmarks/p1_dense_parts.py --ab``, 30 rounds, loaded 2-core machine). Asking
for the partners' ``force`` and ``torque`` rows while gathering (:func:`prefetch_row`)
took off another 13-17 %: the scatter's read-modify-writes of those rows had been a
quarter of the kernel. Tried and not kept (no gain measured): one division for 1/d, R*
and m*; prefetching the partners' velocity and position rows in the walk; keeping j in
the walk instead of reading ``col`` again; summing i's forces in registers while i stays
the same; no branch for the deepest contact; a Morton order of the particles (1.23x
slower than P1's lattice order, whose partners lie within +-920 rows); the wall contacts
in batches like the pairs (0.92 of the 62 us wall kernel: 0.2 % of a step).

Forces equal those of a one-pass loop to rounding (the same operations; each particle's
contributions are summed in the same order).

**The kernel skeleton.** A law writes only its per-contact arithmetic, compiled
``@numba.njit(inline="always", error_model="numpy")`` at module level of its own module,
and :func:`contact_law_kernels` makes its three kernels of
:class:`granflow.interfaces.ContactLaw` around it (``pair_kernel``,
``threaded_pair_kernel``, ``wall_kernel``), the same skeleton for every law. Usually that
arithmetic is one scalar function (what the built-in laws give)::

    law_force(h_0, ..., h_H-1, nx, ny, nz, delta, vx, vy, vz, R, m, p_0, ..., p_P-1, dt)
        -> (fn, kn, ftx, fty, ftz, h_0', ..., h_H-1')

    hertz_mindlin_pair_kernel, hertz_mindlin_threaded_kernel, hertz_mindlin_wall_kernel = (
        contact_law_kernels(force=_hm_force, history=3, parameters=5))

It gets a contact's ``history`` floats (H <= :data:`HISTORY_SLOTS`), the unit normal
(from j to i; from the wall into a particle), the overlap, the velocity of i's surface
relative to j's (or the wall's) at the contact point, the effective radius and mass (a
wall contact: the particle's), the material pair's first ``parameters`` entries of
``pair_parameters()`` (P <= :data:`PARAMETER_SLOTS`) and the step; it returns the normal
force magnitude (>= 0), the tangent normal stiffness, the tangential force on i and the
updated history, without branches (conditional expressions only: the batch loop must
vectorise). A law that needs more (its own gather, the material indices at a wall) gives
the two functions the skeleton calls instead, ``contact_law_kernels(law_batch,
law_wall)``:

``law_batch(n_batch, a, o, dt)``
    The forces of one batch of touching pairs: for ``b < n_batch`` read the gathered
    inputs of pair b from ``a`` (:func:`pair_geometry` gives the contact frame, relative
    velocity, R* and m*; ``a[(H0 + c) * BATCH + b]`` history column c,
    ``a[(P0 + c) * BATCH + b]`` parameter c), write its updated history to
    ``o[(OH0 + c) * BATCH + b]`` and call :func:`store_result`. The scratch holds at
    most :data:`HISTORY_SLOTS` history columns (a law with a wider ``history_width`` is
    refused when it is registered) and :data:`PARAMETER_SLOTS` parameters (more would
    overrun it: keep ``pair_parameters()`` to that many).
``law_wall(wc_hist, k, delta, nx, ny, nz, vx, vy, vz, R, m, params, a, b, dt)``
    One touching wall contact k (overlap ``delta``, unit normal from the wall, surface
    velocity relative to the wall, ``R``/``m`` the particle's radius and contact mass,
    materials ``a`` of the particle and ``b`` of the wall): update ``wc_hist[k]`` and
    return ``(fn, kn, ftx, fty, ftz)``.

The law module assigns the three kernels at module level, after its functions, and sets
them on its class (as staticmethods). A kernel that took the law's functions as
arguments, or closed over them, would never be loaded from numba's on-disk cache, so
:func:`contact_law_kernels` renders the skeleton (:data:`SKELETON_HEAD`, then
:func:`_kernels`) into a small module of its own, ``<kernel dir>/<prefix>_<digest of
the law module's path>.py``, which imports the law's functions from its module, and
imports it: its kernels are ordinary
``cache=True`` functions of a real file. The file is rewritten only when its text changes
(numba keys its cache by the file's time stamp). The text holds the skeleton and a digest
of the law module's source, so an edit to either compiles again, and an edit to granflow
does too (:mod:`granflow.plugin.kernel_cache` extends the stamp of every file that
imports granflow); helpers the law module imports from other files of its own are
not followed (numba's own rule). The kernel dir is ``$GRANFLOW_KERNEL_DIR``, else
``$NUMBA_CACHE_DIR/granflow-kernels``, else ``$XDG_CACHE_HOME/granflow/kernels`` (by
default ``~/.cache/granflow/kernels``); it lies outside granflow's sources, whose digest
keys every cached kernel.
"""

from __future__ import annotations

import hashlib
import importlib.util
import math
import os
import sys
import tempfile
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numba
import numpy as np
from llvmlite import ir
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic

#: touching pairs per batch: long enough for the vector loop to amortise its set-up,
#: short enough that the scratch (about 40 x 64 doubles) stays in the L1 cache
BATCH = 64

# ---- inputs gathered for each touching pair (rows of the scratch ``a``)
#: centre distance vector x_i - x_j
DX, DY, DZ = 0, 1, 2
#: translational velocity difference v_i - v_j
VX, VY, VZ = 3, 4, 5
#: angular velocities of i and of j
WIX, WIY, WIZ, WJX, WJY, WJZ = 6, 7, 8, 9, 10, 11
#: radii and contact masses of i and j
RI, RJ, MI, MJ = 12, 13, 14, 15
#: first history slot (HISTORY_SLOTS values follow)
H0 = 16
HISTORY_SLOTS = 3
#: first material-pair parameter (PARAMETER_SLOTS values follow)
P0 = H0 + HISTORY_SLOTS
PARAMETER_SLOTS = 8
N_INPUTS = P0 + PARAMETER_SLOTS

#: the fused energy ledger's rows after these (granflow.engine.contact_energy_kernels):
#: the half kick of the step (``prev``, rows of v(t+dt/2) - v(t), w likewise) of i minus
#: j's, of i's and of j's angular velocity
LEDGER_DV = N_INPUTS
LEDGER_DWI = LEDGER_DV + 3
LEDGER_DWJ = LEDGER_DV + 6
N_LEDGER_INPUTS = LEDGER_DV + 9

# ---- results of each touching pair (rows of the scratch ``o``)
#: force on i (j receives minus this)
FX, FY, FZ = 0, 1, 2
#: torques on i and on j
TIX, TIY, TIZ, TJX, TJY, TJZ = 3, 4, 5, 6, 7, 8
#: normal force magnitude, normal tangent stiffness, overlap / smaller radius
FN, KN, DEPTH = 9, 10, 11
#: first updated history slot
OH0 = 12
N_OUTPUTS = OH0 + HISTORY_SLOTS


@numba.njit(inline="always", error_model="numpy")
def pair_geometry(a, b):
    """Contact frame and relative surface velocity of pair ``b`` of a batch.

    Returns the unit normal (from j to i), the overlap, the lever arms of i and j
    (centre to the middle of the overlap), the velocity of i's surface relative to j's
    at the contact point, the effective radius and the effective mass.
    """
    k = BATCH
    dx = a[DX * k + b]
    dy = a[DY * k + b]
    dz = a[DZ * k + b]
    ri = a[RI * k + b]
    rj = a[RJ * k + b]
    d = math.sqrt(dx * dx + dy * dy + dz * dz)
    rsum = ri + rj
    delta = rsum - d
    inv_d = 1.0 / d
    nx = dx * inv_d
    ny = dy * inv_d
    nz = dz * inv_d
    ai = ri - 0.5 * delta
    aj = rj - 0.5 * delta
    wx = ai * a[WIX * k + b] + aj * a[WJX * k + b]
    wy = ai * a[WIY * k + b] + aj * a[WJY * k + b]
    wz = ai * a[WIZ * k + b] + aj * a[WJZ * k + b]
    vx = a[VX * k + b] - (wy * nz - wz * ny)
    vy = a[VY * k + b] - (wz * nx - wx * nz)
    vz = a[VZ * k + b] - (wx * ny - wy * nx)
    mi = a[MI * k + b]
    mj = a[MJ * k + b]
    radius_eff = ri * rj / rsum
    mass_eff = mi * mj / (mi + mj)
    return nx, ny, nz, delta, ai, aj, vx, vy, vz, radius_eff, mass_eff


@numba.njit(inline="always", error_model="numpy")
def store_result(o, b, nx, ny, nz, delta, ai, aj, fn, kn, ftx, fty, ftz, depth):
    """Force and torques of a central normal force ``fn`` plus a tangential force ``ft``
    at the contact point (both torques are -a (n x Ft))."""
    k = BATCH
    o[FX * k + b] = fn * nx + ftx
    o[FY * k + b] = fn * ny + fty
    o[FZ * k + b] = fn * nz + ftz
    cx = ny * ftz - nz * fty
    cy = nz * ftx - nx * ftz
    cz = nx * fty - ny * ftx
    o[TIX * k + b] = -ai * cx
    o[TIY * k + b] = -ai * cy
    o[TIZ * k + b] = -ai * cz
    o[TJX * k + b] = -aj * cx
    o[TJY * k + b] = -aj * cy
    o[TJZ * k + b] = -aj * cz
    o[FN * k + b] = fn
    o[KN * k + b] = kn
    o[DEPTH * k + b] = depth


# Unsigned indices. numba lets a negative index count from the end of an array, so every
# access through a signed index it cannot prove non-negative (one loaded from memory, such
# as a partner j or a row start, or a running count) pays a test and a select. Indices
# that are np.uint64 skip it: measured 18 % off the Hertz-Mindlin pair kernel on the
# dense P1 bed, with bit-identical forces. numba types uint64 + int64 as float64, so
# every term of an unsigned index expression is unsigned: the row offsets below, ``_S``,
# and loop counters converted with ``_u``.
_u = np.uint64
_S = _u(BATCH)
_DX, _VX, _WIX, _WJX = _u(DX * BATCH), _u(VX * BATCH), _u(WIX * BATCH), _u(WJX * BATCH)
_RI, _RJ, _MI, _MJ = _u(RI * BATCH), _u(RJ * BATCH), _u(MI * BATCH), _u(MJ * BATCH)
_H0, _P0 = _u(H0 * BATCH), _u(P0 * BATCH)
_FX, _TIX, _TJX = _u(FX * BATCH), _u(TIX * BATCH), _u(TJX * BATCH)
_FN, _KN, _DEPTH, _OH0 = _u(FN * BATCH), _u(KN * BATCH), _u(DEPTH * BATCH), _u(OH0 * BATCH)
_LDV, _LDWI, _LDWJ = _u(LEDGER_DV * BATCH), _u(LEDGER_DWI * BATCH), _u(LEDGER_DWJ * BATCH)


@intrinsic
def prefetch_row(typingctx, array, index):
    """A hint to the processor that row ``index`` of the C-contiguous 2-D ``array`` is
    about to be written (x86 ``prefetchw``; it changes no value). The scatter adds each
    batch's forces to its partners' rows of ``force`` and ``torque``, scattered over the
    arrays; asking for them while the batch is gathered lets the law's loop hide their
    cache misses: measured 13-17 % off the Hertz-Mindlin pair kernel on the dense P1 bed,
    bit-identical forces."""
    sig = types.void(array, index)

    def codegen(context, builder, signature, args):
        array_type, index_type = signature.args
        view = context.make_array(array_type)(context, builder, args[0])
        row = context.cast(builder, args[1], index_type, types.intp)
        zero = context.get_constant(types.intp, 0)
        pointer = cgutils.get_item_pointer2(
            context, builder, data=view.data, shape=cgutils.unpack_tuple(builder, view.shape),
            strides=cgutils.unpack_tuple(builder, view.strides), layout=array_type.layout,
            inds=[row, zero], wraparound=False, boundscheck=False)
        i32 = ir.IntType(32)
        # named like numba's own memcpy (p0i8 where LLVM's pointers are typed; a newer
        # LLVM upgrades the name to its opaque-pointer p0)
        hint = cgutils.get_or_insert_function(
            builder.module, ir.FunctionType(ir.VoidType(), [cgutils.voidptr_t, i32, i32, i32]),
            f"llvm.prefetch.{cgutils.voidptr_t.intrinsic_name}")
        # write intent, keep in all cache levels, data cache
        builder.call(hint, [builder.bitcast(pointer, cgutils.voidptr_t), i32(1), i32(3), i32(1)])
        return context.get_dummy_value()

    return sig, codegen


@numba.njit(cache=True, nogil=True, error_model="numpy")
def touching_pairs(row_start, col, pos, radius, hist, fn_out, kn_out, touch_k, touch_i):
    """Indices (pair, row) of the touching pairs of ``row_start``'s rows; returns how many.

    Clears ``fn_out``/``kn_out`` and the history of every pair that does not touch.
    Coincident centres (d = 0) have no normal and count as not touching.
    """
    n_rows = row_start.shape[0] - 1
    width = hist.shape[1]
    count = _u(0)
    for row in range(n_rows):
        i = _u(row)
        xi = pos[i, 0]
        yi = pos[i, 1]
        zi = pos[i, 2]
        ri = radius[i]
        for pair in range(row_start[i], row_start[i + _u(1)]):
            k = _u(pair)
            j = _u(col[k])
            dx = xi - pos[j, 0]
            dy = yi - pos[j, 1]
            dz = zi - pos[j, 2]
            d2 = dx * dx + dy * dy + dz * dz
            rsum = ri + radius[j]
            touches = (d2 < rsum * rsum) & (d2 > 0.0)
            keep = 1.0 if touches else 0.0
            if width == 3:  # the common tangential spring, unrolled
                hist[k, 0] *= keep
                hist[k, 1] *= keep
                hist[k, 2] *= keep
            else:
                for c in range(width):
                    hist[k, _u(c)] *= keep
            fn_out[k] = 0.0
            kn_out[k] = 0.0
            # always written, kept only when the count advances: no branch
            touch_k[count] = pair
            touch_i[count] = row
            count += _u(touches)
    return np.int64(count)


@numba.njit(inline="always", error_model="numpy")
def walk_batch(row, pair, row_start, col, pos, radius, hist, fn_out, kn_out, touch_k,
               touch_i, a):
    """The next batch of touching pairs, from row ``row``, pair ``pair`` on: the pass of
    :func:`touching_pairs` and the first part of :func:`gather` in one, while each
    partner's row and the pairs' history are in the cache.

    Writes up to :data:`BATCH` touching pairs' (pair, row) into ``touch_k``/``touch_i``
    and their centre distance vector, radii and history into the scratch ``a`` (the rows
    :func:`gather_rest` does not fill); clears ``fn_out``/``kn_out`` and the history of
    every pair it passes (the scatter writes the touching pairs' new history). Returns
    ``(row, pair, count)``: where the next batch starts and how many pairs this one holds
    (fewer than BATCH: the rows are done).
    """
    n_rows = row_start.shape[0] - 1
    width = hist.shape[1]
    count = _u(0)
    while row < n_rows:
        i = _u(row)
        xi = pos[i, 0]
        yi = pos[i, 1]
        zi = pos[i, 2]
        ri = radius[i]
        end = row_start[i + _u(1)]
        while pair < end:
            k = _u(pair)
            j = _u(col[k])
            dx = xi - pos[j, 0]
            dy = yi - pos[j, 1]
            dz = zi - pos[j, 2]
            rj = radius[j]
            d2 = dx * dx + dy * dy + dz * dz
            rsum = ri + rj
            touches = (d2 < rsum * rsum) & (d2 > 0.0)
            # always written into the next free slot, kept only when the count advances:
            # no branch
            a[_DX + count] = dx
            a[_DX + _S + count] = dy
            a[_DX + _u(2) * _S + count] = dz
            a[_RI + count] = ri
            a[_RJ + count] = rj
            if width == 3:  # the common tangential spring, unrolled
                a[_H0 + count] = hist[k, 0]
                a[_H0 + _S + count] = hist[k, 1]
                a[_H0 + _u(2) * _S + count] = hist[k, 2]
                hist[k, 0] = 0.0
                hist[k, 1] = 0.0
                hist[k, 2] = 0.0
            else:
                for c in range(width):
                    uc = _u(c)
                    a[_H0 + uc * _S + count] = hist[k, uc]
                    hist[k, uc] = 0.0
            fn_out[k] = 0.0
            kn_out[k] = 0.0
            touch_k[count] = k
            touch_i[count] = i
            count += _u(touches)
            pair += 1
            if count == _S:  # the batch is full (taken once a batch: predicted)
                return row, pair, np.int64(count)
        row += 1
    return row, pair, np.int64(count)


@numba.njit(inline="always", error_model="numpy")
def gather_rest(n_batch, touch_k, touch_i, col, vel, omega, mass, material, params, a,
                force, torque):
    """What :func:`walk_batch` left to gather of a batch: velocity difference, angular
    velocities, contact masses and, with more than one material, the material pair's
    parameters (one material: :func:`fill_parameters` has filled them once); and the
    partners' rows of ``force`` and ``torque`` asked for (:func:`prefetch_row`) for the
    scatter."""
    gather_rest_and_kicks(n_batch, touch_k, touch_i, col, vel, omega, None, mass, material,
                          params, a, force, torque)


@numba.njit(inline="always", error_model="numpy")
def gather_rest_and_kicks(n_batch, touch_k, touch_i, col, vel, omega, prev, mass, material,
                          params, a, force, torque):
    """:func:`gather_rest`; with ``prev`` (rows, 6: each particle's half kick of the step,
    v(t+dt/2) - v(t), and w likewise: the fused energy ledger's) also the ledger rows
    (:data:`LEDGER_DV` ...: the difference of i's and j's kicks, and i's and j's angular
    ones), in the same loop (a second loop would load each pair's indices again)."""
    n_par = params.shape[2]
    single = params.shape[0] == 1
    for slot in range(n_batch):
        b, k, i, j = _slot_indices(0, slot, touch_k, touch_i, col)
        prefetch_row(force, j)
        prefetch_row(torque, j)
        for c in range(3):
            uc = _u(c)
            row = uc * _S + b
            a[_VX + row] = vel[i, uc] - vel[j, uc]
            a[_WIX + row] = omega[i, uc]
            a[_WJX + row] = omega[j, uc]
            if prev is not None:  # a compile-time branch: None is its own type
                a[_LDV + row] = prev[i, uc] - prev[j, uc]
                a[_LDWI + row] = prev[i, _u(3) + uc]
                a[_LDWJ + row] = prev[j, _u(3) + uc]
        a[_MI + b] = mass[i]
        a[_MJ + b] = mass[j]
        if not single:
            ma = _u(material[i])
            mb = _u(material[j])
            for c in range(n_par):
                a[_P0 + _u(c) * _S + b] = params[ma, mb, _u(c)]


@numba.njit(inline="always", error_model="numpy")
def fill_parameters(params, a):
    """One material: its parameters into every slot of the scratch's parameter rows,
    once a kernel call (no gather overwrites them)."""
    if params.shape[0] == 1:
        for c in range(params.shape[2]):
            value = params[0, 0, c]
            row = _P0 + _u(c) * _S
            for slot in range(BATCH):
                a[row + _u(slot)] = value


@numba.njit(inline="always", error_model="numpy")
def _slot_indices(first, slot, touch_k, touch_i, col):
    """Batch slot b, pair k, row i and partner j of touching pair ``first + slot``, all
    unsigned."""
    k = _u(touch_k[first + slot])
    return _u(slot), k, _u(touch_i[first + slot]), _u(col[k])


@numba.njit(inline="always", error_model="numpy")
def gather(first, n_batch, touch_k, touch_i, col, pos, vel, omega, radius, mass, material,
           params, hist, a):
    """Everything the law needs of touching pairs ``first`` .. ``first + n_batch`` into
    the batch scratch ``a``, in one loop: the two-pass kernel's gather (the pair kernels
    now walk the rows a batch at a time, :func:`walk_batch` and :func:`gather_rest`; kept
    for the benchmark that sets the two side by side, ``benchmarks/p1_dense_parts.py``)."""
    n_par = params.shape[2]
    width = hist.shape[1]
    single = params.shape[0] == 1
    for slot in range(n_batch):
        b, k, i, j = _slot_indices(first, slot, touch_k, touch_i, col)
        for c in range(3):
            uc = _u(c)
            row = uc * _S + b
            a[_DX + row] = pos[i, uc] - pos[j, uc]
            a[_VX + row] = vel[i, uc] - vel[j, uc]
            a[_WIX + row] = omega[i, uc]
            a[_WJX + row] = omega[j, uc]
        a[_RI + b] = radius[i]
        a[_RJ + b] = radius[j]
        a[_MI + b] = mass[i]
        a[_MJ + b] = mass[j]
        for c in range(width):
            a[_H0 + _u(c) * _S + b] = hist[k, _u(c)]
        if not single:
            ma = _u(material[i])
            mb = _u(material[j])
            for c in range(n_par):
                a[_P0 + _u(c) * _S + b] = params[ma, mb, _u(c)]
    if single:  # one material: the same parameters for the whole batch
        for c in range(n_par):
            value = params[0, 0, c]
            row = _P0 + _u(c) * _S
            for slot in range(n_batch):
                a[row + _u(slot)] = value


@numba.njit(inline="always", error_model="numpy")
def scatter(first, n_batch, touch_k, touch_i, col, o, hist, fn_out, kn_out, force, torque,
            deepest):
    """Add the batch's forces and torques; returns the deepest contact so far."""
    width = hist.shape[1]
    depth, di, dj = deepest
    for slot in range(n_batch):
        b, k, i, j = _slot_indices(first, slot, touch_k, touch_i, col)
        for c in range(3):
            uc = _u(c)
            row = uc * _S + b
            f = o[_FX + row]
            force[i, uc] += f
            force[j, uc] -= f
            torque[i, uc] += o[_TIX + row]
            torque[j, uc] += o[_TJX + row]
        for c in range(width):
            hist[k, _u(c)] = o[_OH0 + _u(c) * _S + b]
        fn_out[k] = o[_FN + b]
        kn_out[k] = o[_KN + b]
        r = o[_DEPTH + b]
        if r > depth:
            depth = r
            di = np.int64(i)
            dj = np.int64(j)
    return depth, di, dj


# ---- particle-wall contacts (the wall kernel of the skeleton below). Wall contacts are
# few (a few percent of the pairs), so these are plain scalar loops.


@numba.njit(inline="always", error_model="numpy")
def clear_wall_contact(k, wc_hist, wc_fn, wc_kn):
    """A listed wall contact (or pair) that does not touch: no force, no history."""
    for c in range(wc_hist.shape[1]):
        wc_hist[k, c] = 0.0
    wc_fn[k] = 0.0
    wc_kn[k] = 0.0


@numba.njit(inline="always", error_model="numpy")
def wall_geometry(k, wc_particle, wc_normal, wc_overlap, wc_wall_vel, vel, omega, radius):
    """Particle, overlap, unit normal (wall to particle), lever arm (centre to the middle
    of the overlap) and the velocity of the particle's surface relative to the wall at the
    contact point, of wall contact k."""
    i = wc_particle[k]
    delta = wc_overlap[k]
    nx = wc_normal[k, 0]
    ny = wc_normal[k, 1]
    nz = wc_normal[k, 2]
    ai = radius[i] - 0.5 * delta
    vx, vy, vz = wall_surface_velocity(k, i, nx, ny, nz, ai, vel, omega, wc_wall_vel)
    return i, delta, nx, ny, nz, ai, vx, vy, vz


@numba.njit(inline="always", error_model="numpy")
def wall_surface_velocity(k, i, nx, ny, nz, ai, vel, omega, wc_wall_vel):
    """Velocity of particle i's surface at the contact point (lever arm ``ai`` along
    ``-n``) relative to the wall of wall contact k."""
    vx = vel[i, 0] - ai * (omega[i, 1] * nz - omega[i, 2] * ny) - wc_wall_vel[k, 0]
    vy = vel[i, 1] - ai * (omega[i, 2] * nx - omega[i, 0] * nz) - wc_wall_vel[k, 1]
    vz = vel[i, 2] - ai * (omega[i, 0] * ny - omega[i, 1] * nx) - wc_wall_vel[k, 2]
    return vx, vy, vz


@numba.njit(inline="always", error_model="numpy")
def add_vector(array, i, x, y, z):
    """array[i] += (x, y, z)."""
    array[i, 0] += x
    array[i, 1] += y
    array[i, 2] += z


@numba.njit(inline="always", error_model="numpy")
def add_wall_contact(k, i, w, delta, nx, ny, nz, ai, fn, kn, ftx, fty, ftz, radius, wc_fn,
                     wc_kn, force, torque, wall_force, deepest):
    """Store fn and kn of wall contact k, add the force ``fn n + Ft`` and the torque
    ``-a (n x Ft)`` to particle i and minus the force to wall w; returns the deepest
    contact so far (overlap / radius, i, -1 - w)."""
    fx = fn * nx + ftx
    fy = fn * ny + fty
    fz = fn * nz + ftz
    add_vector(force, i, fx, fy, fz)
    add_vector(wall_force, w, -fx, -fy, -fz)
    add_vector(torque, i, -ai * (ny * ftz - nz * fty), -ai * (nz * ftx - nx * ftz),
               -ai * (nx * fty - ny * ftx))
    wc_fn[k] = fn
    wc_kn[k] = kn
    return deeper(deepest, delta / radius[i], i, -1 - w)


@numba.njit(inline="always", error_model="numpy")
def deeper(deepest, ratio, i, j):
    """The deeper of ``deepest`` = (overlap / radius, i, j) and this contact's."""
    if ratio > deepest[0]:
        return ratio, np.int64(i), np.int64(j)
    return deepest


# ---- scalar pair helpers, for a law that writes its own pair kernel (one whose history
# does not fit the batch scratch): the same frame and force bookkeeping as the skeleton's.


@numba.njit(inline="always", error_model="numpy")
def pair_contact(i, j, pos, vel, omega, radius):
    """Overlap, unit normal (j to i), lever arms (centres to the middle of the overlap)
    and the velocity of i's surface relative to j's at the contact point, of particles i
    and j; the overlap is 0 (and the rest undefined) when they do not touch."""
    dx = pos[i, 0] - pos[j, 0]
    dy = pos[i, 1] - pos[j, 1]
    dz = pos[i, 2] - pos[j, 2]
    d = math.sqrt(dx * dx + dy * dy + dz * dz)
    delta = radius[i] + radius[j] - d
    if delta <= 0.0 or d == 0.0:
        return 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    nx = dx / d
    ny = dy / d
    nz = dz / d
    ai = radius[i] - 0.5 * delta
    aj = radius[j] - 0.5 * delta
    vx, vy, vz = pair_surface_velocity(i, j, nx, ny, nz, ai, aj, vel, omega)
    return delta, nx, ny, nz, ai, aj, vx, vy, vz


@numba.njit(inline="always", error_model="numpy")
def pair_surface_velocity(i, j, nx, ny, nz, ai, aj, vel, omega):
    """Velocity of i's surface relative to j's at the contact point, of particles i and j
    with unit normal n (j to i) and lever arms ``ai``, ``aj``."""
    wx = ai * omega[i, 0] + aj * omega[j, 0]
    wy = ai * omega[i, 1] + aj * omega[j, 1]
    wz = ai * omega[i, 2] + aj * omega[j, 2]
    vx = vel[i, 0] - vel[j, 0] - (wy * nz - wz * ny)
    vy = vel[i, 1] - vel[j, 1] - (wz * nx - wx * nz)
    vz = vel[i, 2] - vel[j, 2] - (wx * ny - wy * nx)
    return vx, vy, vz


@numba.njit(inline="always", error_model="numpy")
def add_pair_contact(i, j, nx, ny, nz, ai, aj, fn, ftx, fty, ftz, force, torque):
    """Add the force ``fn n + Ft`` on i (minus it on j) and the torques ``-a (n x Ft)``
    on both."""
    fx = fn * nx + ftx
    fy = fn * ny + fty
    fz = fn * nz + ftz
    add_vector(force, i, fx, fy, fz)
    add_vector(force, j, -fx, -fy, -fz)
    cx = ny * ftz - nz * fty
    cy = nz * ftx - nx * ftz
    cz = nx * fty - ny * ftx
    add_vector(torque, i, -ai * cx, -ai * cy, -ai * cz)
    add_vector(torque, j, -aj * cx, -aj * cy, -aj * cz)


@numba.njit(cache=True, nogil=True, error_model="numpy")
def scratch(row_start):
    """Touching-pair index lists for ``row_start``'s pairs and the batch scratch a, o."""
    n_rows = row_start.shape[0] - 1
    span = row_start[n_rows] - row_start[0]  # int32: a chunk holds < 2**31 pairs
    return (np.empty(span + 1, np.int32), np.empty(span + 1, np.int32),
            np.empty(N_INPUTS * BATCH), np.empty(N_OUTPUTS * BATCH))


@numba.njit(cache=True, nogil=True, error_model="numpy")
def batch_scratch():
    """One batch's (pair, row) lists and the scratch a, o of :func:`walk_batch`."""
    return (np.empty(BATCH, np.uint64), np.empty(BATCH, np.uint64),
            np.empty(N_INPUTS * BATCH), np.empty(N_OUTPUTS * BATCH))


@numba.njit(cache=True, nogil=True)
def clear_rows(n, buffer):
    """buffer[:n] = 0: a thread's private force buffer, cleared by that thread (from a
    law's threaded kernel, or from Python without holding the GIL)."""
    for i in range(n):
        for c in range(3):
            buffer[i, c] = 0.0


@numba.njit(inline="always", error_model="numpy")
def write_stats(stats, n_touch, deepest):
    stats[0] = n_touch
    stats[1] = deepest[0]
    stats[2] = deepest[1]
    stats[3] = deepest[2]


# ----------------------------------------------------------------------------- skeleton

#: the head of a contact law's kernel module: what the kernels import, and the law
SKELETON_HEAD = '''"""Kernels of the contact law in {module}: the skeleton of granflow.contact.batch
around its {names}. Written by granflow.contact.batch.contact_law_kernels (rewritten
whenever it would differ); do not edit."""
# law module source sha256 {digest}

import numba

from granflow.contact.batch import (
    BATCH,
    H0,
    OH0,
    P0,
    RI,
    RJ,
    add_wall_contact,
    batch_scratch,
    clear_rows,
    clear_wall_contact,
    fill_parameters,
    gather_rest,
    pair_geometry,
    scatter,
    scratch,
    store_result,
    touching_pairs,
    walk_batch,
    wall_geometry,
    write_stats,
)
{law}'''

#: a pair kernel: the batched walk, the rest of the gather, the law's batch function and
#: the scatter; a variant (the ledger's, the balance's) names its own inputs, scratch,
#: gather and batch function and adds its sums after each batch and at the end
PAIR_KERNEL = '''

@numba.njit(cache=True, nogil=True, error_model="numpy")
def {name}(row_start, col, pos, vel, omega, {inputs}radius, mass, material, params,
        dt, hist, fn_out, kn_out, force, torque, stats):
    touch_k, touch_i, a, o{sums} = {scratch}()
    fill_parameters(params, a)
    row = 0
    pair = row_start[0]
    n_touch = 0
    deepest = (0.0, -1, -1)
    while True:
        row, pair, n_batch = walk_batch(row, pair, row_start, col, pos, radius, hist,
                                        fn_out, kn_out, touch_k, touch_i, a)
        if n_batch == 0:
            break
        {gather}(n_batch, touch_k, touch_i, col, vel, omega, {inputs}mass, material,
            params, a, force, torque)
        {batch}(n_batch, a, o, dt)
{each_batch}        deepest = scatter(0, n_batch, touch_k, touch_i, col, o, hist, fn_out, kn_out,
                          force, torque, deepest)
        n_touch += n_batch
        if n_batch < BATCH:
            break
    write_stats(stats, n_touch, deepest)
{at_end}'''

#: all chunks of the pair list in one parallel loop around a pair kernel (see
#: granflow.contact.parallel)
THREADED_KERNEL = '''

@numba.njit(cache=True, parallel=True, error_model="numpy")
def {name}(row_starts, col, pos, vel, omega, {inputs}radius, mass, material, params, dt,
        hist, fn_out, kn_out, force, torque, buffer_force, buffer_torque, n, chunk_stats):
    """All chunks of the pair list in one parallel loop (see granflow.contact.parallel)."""
    for t in numba.prange(row_starts.shape[0]):
        if t == 0:
            {pair}(row_starts[0], col, pos, vel, omega, {inputs}radius, mass, material,
                params, dt, hist, fn_out, kn_out, force, torque, chunk_stats[0])
        else:
            clear_rows(n, buffer_force[t - 1])
            clear_rows(n, buffer_torque[t - 1])
            {pair}(row_starts[t], col, pos, vel, omega, {inputs}radius, mass, material,
                params, dt, hist, fn_out, kn_out, buffer_force[t - 1],
                buffer_torque[t - 1], chunk_stats[t])
'''

#: a wall kernel: the law at each touching wall contact and its force on the particle and
#: the wall; a variant names its inputs and adds its sums per contact and at the end
WALL_KERNEL = '''

@numba.njit(cache=True, nogil=True, error_model="numpy")
def {name}(n_wc, wc_particle, wc_material, wc_wall, wc_normal, wc_overlap,
        wc_point, wc_wall_vel, pos, vel, omega, {inputs}radius, mass, material, params, dt,
        wc_hist, wc_fn, wc_kn, force, torque, wall_force, stats):
    touching = 0
    deepest = (0.0, -1, -1)
{sums}    for k in range(n_wc):
        if wc_overlap[k] <= 0.0:
            clear_wall_contact(k, wc_hist, wc_fn, wc_kn)
            continue
        i, delta, nx, ny, nz, ai, vx, vy, vz = wall_geometry(
            k, wc_particle, wc_normal, wc_overlap, wc_wall_vel, vel, omega, radius)
        a = material[i]
        b = wc_material[k]
        # a wall has infinite radius and mass: R* = r_i, m* = m_i
        fn, kn, ftx, fty, ftz = law_wall(wc_hist, k, delta, nx, ny, nz, vx, vy, vz,
                                         radius[i], mass[i], params, a, b, dt)
{each_contact}        deepest = add_wall_contact(
            k, i, wc_wall[k], delta, nx, ny, nz, ai, fn, kn, ftx, fty, ftz, radius, wc_fn,
            wc_kn, force, torque, wall_force, deepest)
        touching += 1
    write_stats(stats, touching, deepest)
{at_end}'''


def _kernels(prefix: str, inputs: str = "", pair: dict[str, str] | None = None,
             wall: dict[str, str] | None = None) -> str:
    """The text of a pair, a threaded and a wall kernel named ``<prefix>_pair_kernel``
    ...: the plain ones, or a variant's (``inputs``: its arguments after the angular
    velocities; ``pair``, ``wall``: its parts of :data:`PAIR_KERNEL` and
    :data:`WALL_KERNEL`)."""
    pair_parts = {"sums": "", "scratch": "batch_scratch", "gather": "gather_rest",
                  "batch": "law_batch", "each_batch": "", "at_end": ""} | (pair or {})
    wall_parts = {"sums": "", "each_contact": "", "at_end": ""} | (wall or {})
    return (PAIR_KERNEL.format(name=f"{prefix}_pair_kernel", inputs=inputs, **pair_parts)
            + THREADED_KERNEL.format(name=f"{prefix}_threaded_kernel",
                                     pair=f"{prefix}_pair_kernel", inputs=inputs)
            + WALL_KERNEL.format(name=f"{prefix}_wall_kernel", inputs=inputs, **wall_parts))


#: the ledger kernels beside the three (rendered for a law given as one scalar force
#: function with the three-slot tangential spring as its history): the same passes that
#: also sum each contact's dissipated power and the sampled counts into ``stats[4:11]``
#: (granflow.engine.contact_energy_kernels: the fused ledger), given each particle's
#: half kick of the step ``prev`` (rows, 6: v(t+dt/2) - v(t), w likewise) and the
#: parameters with the ledger's columns appended
LEDGER_BATCH = '''

from granflow.contact.batch import gather_rest_and_kicks
from granflow.engine.contact_energy_kernels import (
    ledger_batch_scratch,
    store_pair_powers,
    sum_powers,
    wall_powers,
    write_powers,
)
'''

#: what the ledger's batch function adds after a pair's stores: its powers
LEDGER_PAIR_POWERS = '''\
        store_pair_powers(a, o, b, nx, ny, nz, ai, aj, vx, vy, vz, delta, depth, fn, kn,
                          ftx, fty, ftz, h0, h1, h2, a[(P0 + {n_par}) * s + b],
                          a[(P0 + {n_par1}) * s + b], a[(P0 + {n_par2}) * s + b])
'''

#: the ledger wall kernel's sums at each contact: the powers before the stores to the
#: particles (which the compiler must assume may alias what the powers read): measured
#: 12-18 % off the ledger's wall cost
LEDGER_WALL_SUMS = '''\
        sums = wall_powers(k, i, nx, ny, nz, ai, delta, vx, vy, vz, prev, radius,
                           wc_wall_vel, fn, kn, ftx, fty, ftz, wc_hist,
                           params[a, b, {n_par}], params[a, b, {n_par1}],
                           params[a, b, {n_par2}], sums)
'''

#: the balance kernels beside the three (rendered for a law given as one scalar force
#: function): the same passes that also sum the trapezoidal work into each contact's
#: elastic normal spring over the step into ``stats[4]`` and, at walls, the moving walls'
#: input power into ``stats[5]`` (granflow.engine.contact_energy_kernels: every run's
#: energy balance), given the parameters with the balance's columns appended
BALANCE_BATCH = '''

from granflow.engine.contact_energy_kernels import (
    STAT_BALANCE_WALL_INPUT,
    STAT_ELASTIC_WORK,
    add_elastic_work,
    balance_batch_scratch,
    pair_elastic_work,
    store_elastic_work,
    sum_elastic_work,
    wall_balance,
)
'''

#: what the balance's batch function adds before and after a pair's stores: the work
#: into its normal spring (computed from the inputs before anything is stored)
BALANCE_PAIR_WORK = ('''\
        work = pair_elastic_work(a, b, delta, kn, a[(P0 + {n_par}) * s + b],
                                 a[(P0 + {n_par1}) * s + b], dt)
''', '''\
        store_elastic_work(o, b, work)
''')

BALANCE_WALL_SUMS = '''\
        sums = wall_balance(k, nx, ny, nz, delta, vx, vy, vz, fn, kn, ftx, fty, ftz,
                            wc_wall_vel, params[a, b, {n_par}], params[a, b, {n_par1}], dt,
                            sums)
'''


#: ``law_batch`` and ``law_wall`` of a law given as one scalar force function (filled in by
#: ``contact_law_kernels`` with the law's history and parameter slots)
FORCE_FUNCTIONS = '''from {module} import {force} as law_force
{law_batch}

@numba.njit(inline="always", error_model="numpy")
def law_wall(wc_hist, k, delta, nx, ny, nz, vx, vy, vz, R, m, params, a, b, dt):
    fn, kn, ftx, fty, ftz{h_out} = law_force(
        {wh_in}nx, ny, nz, delta, vx, vy, vz, R, m, {wp_in}dt)
{wh_store}    return fn, kn, ftx, fty, ftz
'''

#: a batch function around a law's scalar force function: the law at each pair of a
#: batch, its updated history and its results stored; a variant (the ledger's, the
#: balance's) adds lines before and after the stores
LAW_BATCH = '''

@numba.njit(inline="always", error_model="numpy")
def {name}(n_batch, a, o, dt):
    s = BATCH
    for b in range(n_batch):
        nx, ny, nz, delta, ai, aj, vx, vy, vz, R, m = pair_geometry(a, b)
        fn, kn, ftx, fty, ftz{h_out} = law_force(
            {h_in}nx, ny, nz, delta, vx, vy, vz, R, m, {p_in}dt)
{before_store}{h_store}        depth = delta / min(a[RI * s + b], a[RJ * s + b])
        store_result(o, b, nx, ny, nz, delta, ai, aj, fn, kn, ftx, fty, ftz, depth)
{after_store}'''


def _row(first: str, c: int) -> str:
    """``a[FIRST * s + b]``, ``a[(FIRST + c) * s + b]``: row c of a scratch block."""
    return f"{first} * s + b" if c == 0 else f"({first} + {c}) * s + b"


def _law_batch(name: str, history: int, parameters: int, before_store: str = "",
               after_store: str = "") -> str:
    """The text of a batch function ``name`` around a scalar force function with
    ``history`` history slots and ``parameters`` parameters (see :data:`LAW_BATCH`)."""
    h = range(history)
    return LAW_BATCH.format(
        name=name, h_out="".join(f", h{c}" for c in h),
        h_in="".join(f"a[{_row('H0', c)}], " for c in h),
        p_in="".join(f"a[{_row('P0', c)}], " for c in range(parameters)),
        h_store="".join(f"        o[{_row('OH0', c)}] = h{c}\n" for c in h),
        before_store=before_store, after_store=after_store)


def _ledger_kernels(prefix: str, parameters: int) -> str:
    """The text of the ledger kernels around a scalar force function with the three-slot
    tangential spring (see :data:`LEDGER_BATCH`)."""
    n_par = {"n_par": parameters, "n_par1": parameters + 1, "n_par2": parameters + 2}
    batch = _law_batch("law_ledger_batch", HISTORY_SLOTS, parameters,
                       after_store=LEDGER_PAIR_POWERS.format(**n_par))
    return LEDGER_BATCH + batch + _kernels(
        f"{prefix}_ledger", "prev, ",
        pair={"scratch": "ledger_batch_scratch", "gather": "gather_rest_and_kicks",
              "batch": "law_ledger_batch",
              "at_end": "    write_powers(stats, sum_powers(o), 0.0)\n"},
        wall={"sums": "    sums = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)\n",
              "each_contact": LEDGER_WALL_SUMS.format(**n_par),
              "at_end": "    write_powers(stats, (sums[0], sums[1], sums[2], sums[4], "
                        "sums[5], sums[6]), sums[3])\n"})


def _balance_kernels(prefix: str, history: int, parameters: int) -> str:
    """The text of the balance kernels around a scalar force function (see
    :data:`BALANCE_BATCH`)."""
    n_par = {"n_par": parameters, "n_par1": parameters + 1}
    before, after = (text.format(**n_par) for text in BALANCE_PAIR_WORK)
    batch = _law_batch("law_balance_batch", history, parameters, before, after)
    return BALANCE_BATCH + batch + _kernels(
        f"{prefix}_balance",
        pair={"sums": ", sums", "scratch": "balance_batch_scratch",
              "batch": "law_balance_batch",
              "each_batch": "        add_elastic_work(n_batch, o, sums)\n",
              "at_end": "    stats[STAT_ELASTIC_WORK] = sum_elastic_work(sums)\n"},
        wall={"sums": "    sums = (0.0, 0.0)\n",
              "each_contact": BALANCE_WALL_SUMS.format(**n_par),
              "at_end": "    stats[STAT_ELASTIC_WORK] = sums[0]\n"
                        "    stats[STAT_BALANCE_WALL_INPUT] = sums[1]\n"})


def _force_functions(module: str, force: str, history: int, parameters: int) -> str:
    """The text of ``law_batch`` and ``law_wall`` around a scalar force function."""
    h = range(history)
    return FORCE_FUNCTIONS.format(
        module=module, force=force, law_batch=_law_batch("law_batch", history, parameters),
        h_out="".join(f", h{c}" for c in h),
        wh_in="".join(f"wc_hist[k, {c}], " for c in h),
        wp_in="".join(f"params[a, b, {c}], " for c in range(parameters)),
        wh_store="".join(f"    wc_hist[k, {c}] = h{c}\n" for c in h))


def kernel_dir() -> Path:
    """Where :func:`contact_law_kernels` writes the laws' kernel modules (module notes)."""
    if os.environ.get("GRANFLOW_KERNEL_DIR"):
        return Path(os.environ["GRANFLOW_KERNEL_DIR"])
    if os.environ.get("NUMBA_CACHE_DIR"):
        return Path(os.environ["NUMBA_CACHE_DIR"]) / "granflow-kernels"
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "granflow" / "kernels"


def _module_level_name(fn: Any, what: str) -> tuple[str, str]:
    """(module, name) of a numba function defined at module level of its module."""
    py_func = getattr(fn, "py_func", None)
    if py_func is None:
        raise TypeError(f"contact_law_kernels: {what} must be a numba.njit function, got "
                        f"{fn!r}")
    module, name = py_func.__module__, py_func.__name__
    if getattr(sys.modules.get(module), name, None) is not fn:
        raise TypeError(f"contact_law_kernels: {what} {name!r} must be defined at module "
                        f"level of {module!r} (the kernel module imports it from there)")
    return module, name


def _write_if_changed(path: Path, text: str) -> bool:
    """Write ``text`` to ``path`` unless it holds it already (numba's cache is keyed by the
    file's time stamp: an unchanged file must stay untouched). Returns False when the
    folder cannot be written."""
    try:
        if path.read_text() == text:
            return True
    except OSError:
        pass
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(f"{path.name}.{os.getpid()}.tmp")
        tmp.write_text(text)
        os.replace(tmp, path)  # atomic: a process starting beside this one sees either
    except OSError:
        return False
    return True


def contact_law_kernels(law_batch: Callable | None = None, law_wall: Callable | None = None,
                        *, force: Callable | None = None, history: int = 0,
                        parameters: int = 0, prefix: str | None = None,
                        with_ledger: bool = False,
                        with_balance: bool = False) -> tuple[Any, ...]:
    """``(pair_kernel, threaded_pair_kernel, wall_kernel)`` of a contact law (see the
    module notes), compiled and cached like any ``cache=True`` kernel: from its scalar
    ``force`` function with ``history`` history slots and ``parameters`` parameters, or
    from its own ``law_batch`` and ``law_wall``. ``prefix`` names the kernels
    (``<prefix>_pair_kernel`` ...; default: the law module's last name).

    ``with_ledger``: a fourth item, the law's ``ledger_kernels`` (pair, threaded, wall:
    the same passes that also sum each contact's dissipated power, :data:`LEDGER_BATCH`),
    rendered for a scalar ``force`` with the three-slot tangential spring as its history;
    None for any other law. ``with_balance``: one more item after those, the law's
    ``balance_kernels`` (pair, threaded, wall: the same passes that also sum the work
    into the elastic normal springs for every run's energy balance,
    :data:`BALANCE_BATCH`), rendered for a scalar ``force``; None for a law given as
    ``law_batch`` and ``law_wall``."""
    if force is not None:
        if law_batch is not None or law_wall is not None:
            raise TypeError("contact_law_kernels: give force, or law_batch and law_wall, "
                            "not both")
        for what, value, most in (("history", history, HISTORY_SLOTS),
                                  ("parameters", parameters, PARAMETER_SLOTS)):
            if isinstance(value, bool) or not isinstance(value, int) or not 0 <= value <= most:
                raise ValueError(f"contact_law_kernels: {what} must be an integer from 0 to "
                                 f"{most} (the batch scratch), got {value!r}")
        module, force_name = _module_level_name(force, "force")
        law = _force_functions(module, force_name, history, parameters)
        names = f"force function {force_name}"
    else:
        if law_batch is None or law_wall is None:
            raise TypeError("contact_law_kernels: give force, or law_batch and law_wall")
        module, batch_name = _module_level_name(law_batch, "law_batch")
        wall_module, wall_name = _module_level_name(law_wall, "law_wall")
        if wall_module != module:
            raise TypeError(f"contact_law_kernels: law_batch ({module}) and law_wall "
                            f"({wall_module}) must come from the same module")
        law = (f"from {module} import {batch_name} as law_batch\n"
               f"from {module} import {wall_name} as law_wall\n")
        names = f"{batch_name} and {wall_name}"
    law_file = Path(sys.modules[module].__file__).resolve()
    prefix = prefix or module.rpartition(".")[2]
    if not prefix.isidentifier():
        raise ValueError(f"contact_law_kernels: prefix {prefix!r} is not a Python name")
    text = SKELETON_HEAD.format(module=module, names=names, law=law,
                                digest=hashlib.sha256(law_file.read_bytes()).hexdigest())
    text += _kernels(prefix)
    if force is not None and history == HISTORY_SLOTS:
        text += _ledger_kernels(prefix, parameters)
    if force is not None:
        text += _balance_kernels(prefix, history, parameters)
    # one file per law module location: two checkouts of a law do not rewrite each other's
    stem = f"{prefix}_{hashlib.sha256(str(law_file).encode()).hexdigest()[:12]}"
    path = kernel_dir() / f"{stem}.py"
    if not _write_if_changed(path, text):
        path = Path(tempfile.mkdtemp(prefix="granflow-kernels-")) / f"{stem}.py"
        path.write_text(text)
        warnings.warn(f"{kernel_dir()} cannot be written: the kernels of {module} are "
                      "compiled in every process (set GRANFLOW_KERNEL_DIR to a writable "
                      "folder)", RuntimeWarning, stacklevel=2)
    name = f"_granflow_kernels_{stem}"
    generated = sys.modules.get(name)
    if generated is None or getattr(generated, "__file__", None) != str(path):
        spec = importlib.util.spec_from_file_location(name, path)
        generated = importlib.util.module_from_spec(spec)
        sys.modules[name] = generated
        spec.loader.exec_module(generated)
    kinds = ("pair", "threaded", "wall")
    kernels = tuple(getattr(generated, f"{prefix}_{kind}_kernel") for kind in kinds)
    for kernel in kernels[:2]:
        # the batch scratch holds this many history columns: ContactLaw.check_history
        # refuses a wider history_width at registration (a check in the kernel would change
        # its compiled code)
        kernel.max_history_width = HISTORY_SLOTS
    extra: list[Any] = []
    if with_ledger:
        extra.append(tuple(getattr(generated, f"{prefix}_ledger_{kind}_kernel")
                           for kind in kinds)
                     if force is not None and history == HISTORY_SLOTS else None)
    if with_balance:
        extra.append(tuple(getattr(generated, f"{prefix}_balance_{kind}_kernel")
                           for kind in kinds) if force is not None else None)
    return (*kernels, *extra)
