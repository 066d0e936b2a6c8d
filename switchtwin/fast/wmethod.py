"""The fast path's integrator: a structured, linearly implicit Rosenbrock W-method.

The switch's equations are those of :mod:`switchtwin.equations` (the parts'
own compiled definitions); this module only integrates them.  A W-method with
an embedded solution one order lower for step-size control runs from a table
(:data:`W_METHODS`) in transformed stages that need no products with W:

    (I - gamma h W) K_i = f(t + alpha_i h, y + h sum_j A_ij K_j) + sum_j C_ij K_j
                          + gamma_i h f_t
    y+ = y + h sum_i m_i K_i,           error = h sum_i e_i K_i

- ROS2 (Verwer et al. 1999): 2 stages, order 2 for *any* W, L-stable; embedded
  order 1.
- ROS34PW2 (Rang & Angermann 2005): 4 stages, order 3 for any W, stiffly accurate
  and L-stable; embedded order 2.

W is the Jacobian with the structure of the switch, and the solve follows the
connectivity: each rail mode is a 2x2 block (eliminated exactly), each drive unit
an 8x8 block, and the connectors couple them only through the forces on the
ports they touch.  Solving (I - gamma h W) z = b eliminates the modes onto the
ports (the one-step port flexibility G, per rail) and the units onto their load
torques, leaving one system for the port forces:

    (I - (M + N / mu) G) F = M U0 + N U0' + (cam terms),

where M and N (by port dof) have entries only where a connector, or a drive
through its connectors, joins two port dofs (``Packed.pair_a``, ``pair_b``).  So
the stiff linear parts (contact and hopper springs, high rail modes, the gearhead
and cam, the current loop) never limit the step; the error estimate does.

A step attempt of ROS34PW2: three stage right-hand sides and four solves, one
factorisation (W is refreshed after every accepted step, so every attempt factors),
and at an accepted step's end the right-hand side and the local Jacobians in one
pass over the parts, and the Hermite samples (ROS34PW2 leaves df/dt out of W, which a
W-method may; ROS2 adds it, the units once more, where something depends on t).  The
unit blocks are inverted at factorisation (Gauss-Jordan), so that each solve
multiplies by them.

Growth with the bearers B.  Each rail's Ritz basis holds one static shape per port
dof besides its low modes (2 B + 17 modes per rail on REPOINT's rail), and the rail
couples every port with every other through its flexibility, so the port-force
system is dense: the port motion and the modal loads (right-hand side, solve) cost
ports x modes, ~B^2; the flexibility G ports^2 x modes and the port system's LU
ports^3, ~B^3.  Measured over 3 to 24 bearers on the symmetric half
(``benchmarks/run.py --only bearers``, ``benchmarks/bearers.json``): exponents 1.36
(right-hand side), 1.52 (solve), 1.75 (factorisation), 1.59 per step attempt, so that
per bearer 24 bearers cost 4.1x what 3 cost.  A cost linear in B would need a rail
whose port system is sparse: the FE rail itself is banded, and condensed onto its
ports (the Schur complement of a chain) block-tridiagonal, at 6 N states per rail.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from switchtwin import equations as eq
from switchtwin.parts.drive import CTH_, RTH_

# Statistics.
STEPS_, REJECTED_, RHS_, JACOBIANS_, TRANSITIONS_ = range(5)
#: An event found before this fraction of its step has the step taken again to end just
#: past it (by this fraction of the step, :func:`integrate_segment`).
EVENT_NEAR_END, EVENT_PAST = 0.999, 1e-4
#: Where the per-state counts of limited steps start in ``stats``.
LIMITED_ = 5

# -- the W-methods --------------------------------------------------------------------------
#: Columns of a method's table (one row per stage): solution weight, weight of the
#: error estimate, stage time (alpha_i), coefficient of h f_t (gamma_i); then the
#: stage matrix A and the coupling matrix C (see :func:`integrate_segment`).
T_WEIGHT, T_ERROR, T_ALPHA, T_GAMMA, T_A = range(5)


def w_method_table(gamma: float, alpha: np.ndarray, gammas: np.ndarray, weights: np.ndarray,
                   embedded: np.ndarray) -> np.ndarray:
    """The table the integrator runs, from a Rosenbrock W-method in the form of
    Hairer & Wanner (IV.7.4): stage matrix ``alpha`` (a_ij, strictly lower), coupling
    ``gammas`` (gamma_ij, lower, gamma on the diagonal), weights b and embedded b^.

    The integrator uses the transformed stages K = (1/(gamma h)) Gamma k, which need
    no products with W:  A = gamma a Gamma^-1, C = I - gamma Gamma^-1 (strictly lower),
    m = gamma b Gamma^-1."""
    inverse = np.linalg.inv(gammas)
    stages = weights.size
    table = np.zeros((stages, T_A + 2 * stages))
    table[:, T_WEIGHT] = gamma * weights @ inverse
    table[:, T_ERROR] = gamma * (weights - embedded) @ inverse
    table[:, T_ALPHA] = alpha.sum(axis=1)
    table[:, T_GAMMA] = gammas.sum(axis=1)
    table[:, T_A:T_A + stages] = np.tril(gamma * alpha @ inverse, -1)
    table[:, T_A + stages:] = np.tril(-gamma * inverse, -1)
    return table


def _ros2() -> tuple[np.ndarray, float, int]:
    """ROS2 (Verwer, Spee, Blom & Hundsdorfer 1999): 2 stages, order 2 for any W,
    L-stable; embedded order 1."""
    gamma = 1.0 + 1.0 / math.sqrt(2.0)
    alpha = np.array([[0.0, 0.0], [1.0, 0.0]])
    gammas = np.array([[gamma, 0.0], [-2.0 * gamma, gamma]])
    weights = np.array([0.5, 0.5])
    embedded = np.array([1.0, 0.0])
    return w_method_table(gamma, alpha, gammas, weights, embedded), gamma, 2


def _ros34pw2() -> tuple[np.ndarray, float, int]:
    """ROS34PW2 (Rang & Angermann 2005): 4 stages, order 3 for any W, stiffly
    accurate and L-stable; embedded order 2."""
    gamma = 4.3586652150845900e-01
    alpha = np.zeros((4, 4))
    alpha[1, 0] = 8.7173304301691801e-01
    alpha[2, :2] = 8.4457060015369423e-01, -1.1299064236484185e-01
    alpha[3, 2] = 1.0
    gammas = gamma * np.eye(4)
    gammas[1, 0] = -8.7173304301691801e-01
    gammas[2, :2] = -9.0338057013044082e-01, 5.4180672388095326e-02
    gammas[3, :3] = 2.4212380706095346e-01, -1.2232505839045147e+00, 5.4526025533510214e-01
    weights = np.array([2.4212380706095346e-01, -1.2232505839045147e+00,
                        1.5452602553351020e+00, 4.3586652150845900e-01])
    embedded = np.array([3.7810903145819369e-01, -9.6042292212423178e-02, 0.5,
                         2.1793326075422950e-01])
    return w_method_table(gamma, alpha, gammas, weights, embedded), gamma, 3


#: name -> (table, gamma, order of the solution); the embedded one is one order lower.
W_METHODS = {"ros2": _ros2(), "ros34pw2": _ros34pw2()}
#: Reassociation lets LLVM vectorise the small dense loops (no NaN tests live there).
LINEAR_ALGEBRA_FASTMATH = {"reassoc", "contract", "arcp"}


class Factors(NamedTuple):
    """The factors of (I - mu W) (:func:`factor`) and the scratch of the solve."""

    fac: np.ndarray          # (M,) modal gains 1 / (1 + mu d + mu^2 w^2)
    flex: np.ndarray         # (P, P) one-step port flexibility, per rail block
    unit_a: np.ndarray       # (D, 8, 8) scratch: I - mu A_d, reduced in place
    unit_inv: np.ndarray     # (D, 8, 8) (I - mu A_d)^-1
    unit_w: np.ndarray       # (D, 8) (I - mu A_d)^-1 mu a_d
    m_mat: np.ndarray        # (P, P) d F / d U, with the drives' feedback
    n_mat: np.ndarray        # (P, P) d F / d U'
    port_a: np.ndarray       # (1, S, S) the port-force system, LU in place (the diagonal
                             # of U holds its reciprocals)
    port_piv: np.ndarray     # (1, S)
    system: np.ndarray       # (P,) position of each port dof in the port system (-1: none)
    u0: np.ndarray           # (P,) scratch: port displacements
    v0: np.ndarray           # (P,) scratch: port velocities
    force: np.ndarray        # (P,) scratch: port forces
    rhs_s: np.ndarray        # (S,) scratch: the port system's right-hand side
    y0: np.ndarray           # (D, 8) scratch: unit solutions
    f0: np.ndarray           # (N,) the integrator's rates at the step's start
    f1: np.ndarray           # (N,) and at its stages and end
    ks: np.ndarray           # (4, N) the stages
    estimate: np.ndarray     # (N,) the error estimate
    stage: np.ndarray        # (N,) a stage's right-hand side
    y_new: np.ndarray        # (N,) the step's solution
    f_t: np.ndarray          # (N,) df/dt
    flex_mu: np.ndarray      # (2,) the mu and half flag ``flex`` was last made for
    unit_local: np.ndarray   # (8,) scratch: a unit's part of a right-hand side


def factors_for(sw: eq.Packed, n_states: int) -> Factors:
    n_modes, n_dofs, n_units = sw.omega2.size, sw.dof_rail.size, sw.unit_state.shape[0]
    return Factors(np.zeros(n_modes), np.zeros((n_dofs, n_dofs)), np.zeros((n_units, 8, 8)),
                   np.zeros((n_units, 8, 8)), np.zeros((n_units, 8)),
                   np.zeros((n_dofs, n_dofs)), np.zeros((n_dofs, n_dofs)),
                   np.zeros((1, n_dofs, n_dofs)), np.zeros((1, n_dofs), dtype=np.int64),
                   np.full(n_dofs, -1, dtype=np.int64), np.zeros(n_dofs), np.zeros(n_dofs),
                   np.zeros(n_dofs), np.zeros(n_dofs), np.zeros((n_units, 8)),
                   np.zeros(n_states), np.zeros(n_states),
                   np.zeros((max(m[0].shape[0] for m in W_METHODS.values()), n_states)),
                   np.zeros(n_states), np.zeros(n_states), np.zeros(n_states),
                   np.zeros(n_states), np.full(2, -1.0), np.zeros(8))


@njit(cache=True, error_model="numpy", fastmath=LINEAR_ALGEBRA_FASTMATH, inline="always")
def lu_factor_block(a, pivots, d, n):
    """In-place LU with partial pivoting of the leading n x n part of the block ``a[d]``
    (blocks of a 3-D array: no array views in the hot loop).  The diagonal of U is stored
    as its reciprocals (the solve multiplies)."""
    for k in range(n):
        best, row = abs(a[d, k, k]), k
        for i in range(k + 1, n):
            if abs(a[d, i, k]) > best:
                best, row = abs(a[d, i, k]), i
        pivots[d, k] = row
        if row != k:
            for j in range(n):
                a[d, k, j], a[d, row, j] = a[d, row, j], a[d, k, j]
        inverse = 1.0 / a[d, k, k]
        a[d, k, k] = inverse
        for i in range(k + 1, n):
            a[d, i, k] *= inverse
            factor = a[d, i, k]
            for j in range(k + 1, n):
                a[d, i, j] -= factor * a[d, k, j]


@njit(cache=True, error_model="numpy", fastmath=LINEAR_ALGEBRA_FASTMATH, inline="always")
def lu_solve_block(a, pivots, d, b, offset, n):
    """Solve in place on ``b[offset: offset + n]`` with the factors of
    :func:`lu_factor_block`."""
    for k in range(n):
        row = pivots[d, k]
        if row != k:
            b[offset + k], b[offset + row] = b[offset + row], b[offset + k]
    for i in range(n):
        total = b[offset + i]
        for j in range(i):
            total -= a[d, i, j] * b[offset + j]
        b[offset + i] = total
    for i in range(n - 1, -1, -1):
        total = b[offset + i]
        for j in range(i + 1, n):
            total -= a[d, i, j] * b[offset + j]
        b[offset + i] = total * a[d, i, i]


@njit(cache=True, error_model="numpy", fastmath=LINEAR_ALGEBRA_FASTMATH, inline="always")
def invert_block(a, inverse, d, n):
    """``inverse[d]`` = the inverse of the leading n x n part of ``a[d]``, by Gauss-Jordan
    elimination with partial pivoting (``a[d]`` is overwritten).  For the small unit blocks,
    which are solved four times or more per factorisation: a product then costs less than
    the two triangular solves."""
    for i in range(n):
        for j in range(n):
            inverse[d, i, j] = 1.0 if i == j else 0.0
    for k in range(n):
        best, row = abs(a[d, k, k]), k
        for i in range(k + 1, n):
            if abs(a[d, i, k]) > best:
                best, row = abs(a[d, i, k]), i
        if row != k:
            for j in range(n):
                a[d, k, j], a[d, row, j] = a[d, row, j], a[d, k, j]
                inverse[d, k, j], inverse[d, row, j] = inverse[d, row, j], inverse[d, k, j]
        # (Columns up to k of ``a`` are not read again.)
        scale = 1.0 / a[d, k, k]
        for j in range(k + 1, n):
            a[d, k, j] *= scale
        for j in range(n):
            inverse[d, k, j] *= scale
        for i in range(n):
            factor = a[d, i, k]
            if i != k and factor != 0.0:
                for j in range(k + 1, n):
                    a[d, i, j] -= factor * a[d, k, j]
                for j in range(n):
                    inverse[d, i, j] -= factor * inverse[d, k, j]


@njit(cache=True, error_model="numpy", fastmath=LINEAR_ALGEBRA_FASTMATH, inline="always")
def _unit_factor(mu, unit_jac, unit_a, unit_inv, unit_w, d, n):
    """Unit ``d``'s block: ``unit_inv[d]`` = (I - mu A_d)^-1 and ``unit_w[d]`` =
    (I - mu A_d)^-1 mu a_d (its response to the load torque); ``n`` (the block's size)
    is a constant where this is inlined."""
    for i in range(n):
        for j in range(n):
            unit_a[d, i, j] = (1.0 if i == j else 0.0) - mu * unit_jac[d, i, j]
    invert_block(unit_a, unit_inv, d, n)
    for i in range(n):
        total = 0.0
        for j in range(n):
            total += unit_inv[d, i, j] * unit_jac[d, j, 8]
        unit_w[d, i] = mu * total


@njit(cache=True, error_model="numpy")
def port_system_index(sw, system, half):
    """Number each port dof in the port-force system (``half``: the representative dofs
    only); returns the system's size.  A dof no connector acts along (the vertical of a
    port whose parts act laterally only: a stock-rail contact, a stretcher bar, a back
    drive, a drive rod) carries no force at all and is left out (-1)."""
    dof_fold = sw.dof_fold
    for j in range(system.size):
        system[j] = -1
    for q in range(sw.pair_a.size):
        system[sw.pair_a[q]] = 0
    size = 0
    for j in range(system.size):
        if system[j] < 0 or (half and dof_fold[j] != j):
            system[j] = -1
        else:
            system[j] = size
            size += 1
    return size


@njit(cache=True, error_model="numpy", fastmath=LINEAR_ALGEBRA_FASTMATH)
def factor(mu, sw, work, fw, half):
    """Factor (I - mu W) from the local Jacobians in ``work`` (see the module docstring);
    ``half``: W restricted to mirror-symmetric vectors, on the representative half."""
    fac, flex, m_mat, n_mat = fw.fac, fw.flex, fw.m_mat, fw.n_mat
    port_a, port_piv, system, unit_a = fw.port_a, fw.port_piv, fw.system, fw.unit_a
    unit_inv, unit_w = fw.unit_inv, fw.unit_w
    sw_cascade, con_active, con_drive, con_kind = sw.cascade, sw.con_active, sw.con_drive, sw.con_kind
    con_port, dof_fold, dof_rail, mode_damping = sw.con_port, sw.dof_fold, sw.dof_rail, sw.mode_damping
    omega2, pair_a, pair_b, rail_active = sw.omega2, sw.pair_a, sw.pair_b, sw.rail_active
    rail_dofs, rail_modes, shape, unit_active = sw.rail_dofs, sw.rail_modes, sw.shape, sw.unit_active
    unit_con, unit_con_ptr, unit_fold, unit_state = sw.unit_con, sw.unit_con_ptr, sw.unit_fold, sw.unit_state
    con_jac, unit_jac = work.con_jac, work.unit_jac
    size = port_system_index(sw, system, half)
    unit_n = 8 if sw_cascade else 5
    # Rails: modal gains and the one-step port flexibility G = mu^2 Phi diag(fac) Phi^T,
    # which depend on mu alone: kept while the step size is (the step controller keeps h
    # when it would grow by less than 20 %).
    same_mu = fw.flex_mu[0] == mu and fw.flex_mu[1] == (1.0 if half else 0.0)
    fw.flex_mu[0], fw.flex_mu[1] = mu, 1.0 if half else 0.0
    for r in range(rail_modes.shape[0]):
        if same_mu:
            break
        if half and not rail_active[r]:
            continue
        first, count = rail_modes[r, 0], rail_modes[r, 1]
        for k in range(count):
            m = first + k
            fac[m] = 1.0 / (1.0 + mu * mode_damping[m] + mu * mu * omega2[m])
        dof0, n_rail = rail_dofs[r, 0], rail_dofs[r, 1]
        for j in range(dof0, dof0 + n_rail):
            if system[j] < 0:           # no force there: its row and column multiply 0
                continue
            for jj in range(j, dof0 + n_rail):
                if system[jj] < 0:
                    continue
                total = 0.0
                for k in range(count):
                    total += shape[j, k] * fac[first + k] * shape[jj, k]
                flex[j, jj] = mu * mu * total
                flex[jj, j] = flex[j, jj]
    # Units: (I - mu A_d) factored, and its response w to the load torque (the block's
    # size a constant in each branch, so that its loops unroll).
    for d in range(unit_state.shape[0]):
        if half and not unit_active[d]:
            continue
        if unit_n == 8:
            _unit_factor(mu, unit_jac, unit_a, unit_inv, unit_w, d, 8)
        else:
            _unit_factor(mu, unit_jac, unit_a, unit_inv, unit_w, d, 5)
    # Port-force relation F = M U + N U' + (cam terms), on the coupling pattern.
    for q in range(pair_a.size):
        m_mat[pair_a[q], pair_b[q]] = 0.0
        n_mat[pair_a[q], pair_b[q]] = 0.0
    for c in range(con_kind.size):
        if half and not con_active[c]:
            continue
        g = con_jac[c]
        d = con_drive[c]
        for out_slot in range(2):
            p = con_port[c, out_slot]
            if p < 0:
                continue
            for out_axis in range(2):
                row = 2 * out_slot + out_axis
                a = 2 * p + out_axis
                for in_slot in range(2):
                    pp = con_port[c, in_slot]
                    if pp < 0:
                        continue
                    for in_axis in range(2):
                        b = 2 * pp + in_axis
                        m_mat[a, b] += g[row, 4 * in_slot + in_axis]
                        n_mat[a, b] += g[row, 4 * in_slot + 2 + in_axis]
                if d >= 0:
                    e = unit_fold[d]
                    coupling = (g[row, 8] * unit_w[e, eq.U_TC]
                                + g[row, 9] * unit_w[e, eq.U_WC])
                    if coupling != 0.0:
                        for i in range(unit_con_ptr[e], unit_con_ptr[e + 1]):
                            cc = unit_con[i]
                            gc = con_jac[cc]
                            for in_slot in range(2):
                                pp = con_port[cc, in_slot]
                                if pp < 0:
                                    continue
                                for in_axis in range(2):
                                    b = 2 * pp + in_axis
                                    m_mat[a, b] += coupling * gc[4, 4 * in_slot + in_axis]
                                    n_mat[a, b] += coupling * gc[4, 4 * in_slot + 2 + in_axis]
    # A = I - (M + N / mu) G, in the port system's numbering.
    for i in range(size):
        for j in range(size):
            port_a[0, i, j] = 1.0 if i == j else 0.0
    for q in range(pair_a.size):
        a, b = pair_a[q], pair_b[q]
        row = system[a]
        if row < 0:
            continue
        m = m_mat[a, b] + n_mat[a, b] / mu
        if m == 0.0:
            continue
        bf = dof_fold[b] if half else b
        r = dof_rail[bf]
        dof0, n_rail = rail_dofs[r, 0], rail_dofs[r, 1]
        for jj in range(dof0, dof0 + n_rail):
            if system[jj] >= 0:
                port_a[0, row, system[jj]] -= m * flex[bf, jj]
    lu_factor_block(port_a, port_piv, 0, size)


@njit(cache=True, error_model="numpy", fastmath=LINEAR_ALGEBRA_FASTMATH)
def solve(mu, b, z, sw, work, fw, half):
    """z = (I - mu W)^-1 b with the factors of :func:`factor` (``half``: for a symmetric
    b, whose solution is symmetric)."""
    fac, flex, force, m_mat = fw.fac, fw.flex, fw.force, fw.m_mat
    n_mat, port_a, port_piv, rhs_s = fw.n_mat, fw.port_a, fw.port_piv, fw.rhs_s
    system, u0, unit_inv = fw.system, fw.u0, fw.unit_inv
    unit_w, v0, y0 = fw.unit_w, fw.v0, fw.y0
    sw_cascade, con_active, con_drive, con_kind = sw.cascade, sw.con_active, sw.con_drive, sw.con_kind
    con_port, dof_fold, dof_rail, mode_q = sw.con_port, sw.dof_fold, sw.dof_rail, sw.mode_q
    mode_v, omega2, pair_a, pair_b = sw.mode_v, sw.omega2, sw.pair_a, sw.pair_b
    rail_active, rail_dofs, rail_modes, shape = sw.rail_active, sw.rail_dofs, sw.rail_modes, sw.shape
    unit_active, unit_con, unit_con_ptr, unit_fold = sw.unit_active, sw.unit_con, sw.unit_con_ptr, sw.unit_fold
    unit_state = sw.unit_state
    con_jac = work.con_jac
    unit_n = 8 if sw_cascade else 5
    size = 0
    # Modes: zv0 = fac (bv - mu w^2 bq), zq0 = bq + mu zv0; port motion U0, U0'.
    for r in range(rail_modes.shape[0]):
        if half and not rail_active[r]:
            continue
        first, count, q_at, v_at = rail_modes[r, 0], rail_modes[r, 1], rail_modes[r, 2], rail_modes[r, 3]
        for k in range(count):
            m = first + k
            zv = fac[m] * (b[v_at + k] - mu * omega2[m] * b[q_at + k])
            z[v_at + k] = zv
            z[q_at + k] = b[q_at + k] + mu * zv
        dof0, n_rail = rail_dofs[r, 0], rail_dofs[r, 1]
        size += n_rail
        for j in range(dof0, dof0 + n_rail):
            tu, tv = 0.0, 0.0
            for k in range(count):
                tu += shape[j, k] * z[q_at + k]
                tv += shape[j, k] * z[v_at + k]
            u0[j] = tu
            v0[j] = tv
    # Units: y0 = (I - mu A_d)^-1 b_d; a winding's temperature on its own (its W is its
    # cooling rate alone: the heating's coupling to the current is left out of W, which a
    # W-method may, and the temperature does not act back).
    local = fw.unit_local
    for d in range(unit_state.shape[0]):
        if half and not unit_active[d]:
            continue
        heat = sw.unit_heat[d]
        if heat >= 0:
            z[heat] = b[heat] / (1.0 + mu / (sw.drive_par[d, RTH_] * sw.drive_par[d, CTH_]))
        for i in range(unit_n):
            local[i] = b[unit_state[d, i]]
        for i in range(unit_n):
            total = 0.0
            for j in range(unit_n):
                total += unit_inv[d, i, j] * local[j]
            y0[d, i] = total
    # The port system's right-hand side: M U0 + N U0' + the cams' own solutions (its size:
    # the dofs :func:`port_system_index` numbered).
    size = 0
    for j in range(dof_rail.size):
        if system[j] >= 0:
            size += 1
    for i in range(size):
        rhs_s[i] = 0.0
    for q in range(pair_a.size):
        a, bb = pair_a[q], pair_b[q]
        row = system[a]
        if row < 0:
            continue
        bf = dof_fold[bb] if half else bb
        rhs_s[row] += m_mat[a, bb] * u0[bf] + n_mat[a, bb] * v0[bf]
    for c in range(con_kind.size):
        d = con_drive[c]
        if d < 0 or (half and not con_active[c]):
            continue
        e = unit_fold[d]
        g = con_jac[c]
        for slot in range(2):
            p = con_port[c, slot]
            if p < 0:
                continue
            for axis in range(2):
                row = system[2 * p + axis]
                if row >= 0:
                    rhs_s[row] += (g[2 * slot + axis, 8] * y0[e, eq.U_TC]
                                      + g[2 * slot + axis, 9] * y0[e, eq.U_WC])
    lu_solve_block(port_a, port_piv, 0, rhs_s, 0, size)
    for j in range(dof_rail.size):
        row = system[j]
        force[j] = rhs_s[row] if row >= 0 else 0.0
    # Ports: U = U0 + G F, U' = U0' + G F / mu.
    for r in range(rail_modes.shape[0]):
        if half and not rail_active[r]:
            continue
        dof0, n_rail = rail_dofs[r, 0], rail_dofs[r, 1]
        for j in range(dof0, dof0 + n_rail):
            total = 0.0
            for jj in range(dof0, dof0 + n_rail):
                total += flex[j, jj] * force[jj]
            u0[j] += total
            v0[j] += total / mu
    # Units: z_d = y0 + w s, s = the load torque's response to the port motion.
    for d in range(unit_state.shape[0]):
        if half and not unit_active[d]:
            continue
        s = 0.0
        for i in range(unit_con_ptr[d], unit_con_ptr[d + 1]):
            c = unit_con[i]
            g = con_jac[c]
            for slot in range(2):
                p = con_port[c, slot]
                if p < 0:
                    continue
                for axis in range(2):
                    j = 2 * p + axis
                    jf = dof_fold[j] if half else j
                    s += g[4, 4 * slot + axis] * u0[jf] + g[4, 4 * slot + 2 + axis] * v0[jf]
        for i in range(unit_n):
            z[unit_state[d, i]] = y0[d, i] + unit_w[d, i] * s
    # Modes: zv = zv0 + fac mu Phi^T F, zq = bq + mu zv.
    for r in range(rail_modes.shape[0]):
        if half and not rail_active[r]:
            continue
        first, count, q_at, v_at = rail_modes[r, 0], rail_modes[r, 1], rail_modes[r, 2], rail_modes[r, 3]
        dof0, n_rail = rail_dofs[r, 0], rail_dofs[r, 1]
        for j in range(dof0, dof0 + n_rail):
            load = mu * force[j]
            if load != 0.0:
                for k in range(count):
                    z[v_at + k] += fac[first + k] * shape[j, k] * load
        for k in range(count):
            z[q_at + k] = b[q_at + k] + mu * z[v_at + k]
    if half:
        eq.mirror(z, sw.mirror_src, sw.mirror_dst)


# -- borrowed arrays (see :func:`switchtwin.equations.borrowed`) -------------------------------
@njit(cache=True, error_model="numpy", inline="always")
def _fresh_w(t, y, f0, f_t, sw, mode, drifts, inputs, work, half, forcing, stats):
    """W (the local Jacobians), the rates ``f0`` and (with ``forcing``) df/dt into ``f_t``
    at the step's start (t, y), counted in ``stats``; returns whether the stages use
    df/dt."""
    eq.rhs_and_jacobians(t, y, f0, sw, mode, drifts, inputs, work, half)
    stats[RHS_] += 1
    forced = forcing and eq.time_derivative(t, y, f0, f_t, sw, mode, drifts, inputs, work,
                                            half)
    stats[JACOBIANS_] += 1
    return forced


@njit(cache=True)
def _borrow_factors(fw):
    return Factors(eq.borrowed(fw.fac), eq.borrowed(fw.flex), eq.borrowed(fw.unit_a),
                   eq.borrowed(fw.unit_inv), eq.borrowed(fw.unit_w), eq.borrowed(fw.m_mat),
                   eq.borrowed(fw.n_mat), eq.borrowed(fw.port_a), eq.borrowed(fw.port_piv),
                   eq.borrowed(fw.system), eq.borrowed(fw.u0), eq.borrowed(fw.v0), eq.borrowed(fw.force),
                   eq.borrowed(fw.rhs_s), eq.borrowed(fw.y0), eq.borrowed(fw.f0), eq.borrowed(fw.f1),
                   eq.borrowed(fw.ks), eq.borrowed(fw.estimate), eq.borrowed(fw.stage),
                   eq.borrowed(fw.y_new), eq.borrowed(fw.f_t), eq.borrowed(fw.flex_mu),
                   eq.borrowed(fw.unit_local))


@njit(cache=True, inline="always")
def _store_knot(k, t, y, f, knot_t, knot_y, knot_f):
    """Knot ``k`` of the dense output: time ``t`` [s], state ``y`` and rates ``f``."""
    knot_t[k] = t
    for i in range(y.size):
        knot_y[k, i] = y[i]
        knot_f[k, i] = f[i]


@njit(cache=True, error_model="numpy")
def dense_samples(times, source, explicit, knot_t, knot_y, knot_f, columns, out):
    """The states' ``columns`` at ``times`` into ``out`` (n, C): a sample whose
    ``source`` is -1 read from ``explicit`` (n, N), the others on the cubic Hermite
    interpolant between knots ``source[i]`` and ``source[i] + 1`` (the integrator's own
    samples' arithmetic, :func:`switchtwin.equations.hermite_value`)."""
    for i in range(times.size):
        j = source[i]
        if j < 0:
            for c in range(columns.size):
                out[i, c] = explicit[i, columns[c]]
            continue
        t = knot_t[j]
        span = knot_t[j + 1] - t
        h10, h01, h11 = eq.hermite_weights((times[i] - t) / span)
        for c in range(columns.size):
            m = columns[c]
            out[i, c] = eq.hermite_value(h10, h01, h11, span, knot_y[j, m], knot_y[j + 1, m],
                                         knot_f[j, m], knot_f[j + 1, m])


# -- the integrator -------------------------------------------------------------------------
@njit(cache=True, error_model="numpy")
def integrate_segment(t0, t1, y, h, out_times, out_states, out_source, knot_t, knot_y,
                      knot_f, knots, n_out, rtol, atol, max_step,
                      jacobian_every, max_steps, sw, mode, drifts, inputs, work, fw, stats,
                      half, stops, tableau, gamma, exponent, safety, filtered, forcing,
                      guard_before, guard_after, guard_scratch, event, transition_step):
    """Integrate from ``t0`` to ``t1`` in place on ``y``, starting with step ``h``.

    ``half`` integrates a symmetric state on its symmetric half.  ``stops`` (sorted) are
    times a step must end at: where the command starts or ends a move, so that no step
    (nor its dense output) straddles the onset.  Writes the state at every
    ``out_times[i]`` in (t0, t1) (Hermite-cubic dense output), starting at index
    ``n_out``, either into ``out_states[i]`` (``out_source[i] = -1``) or, for a step
    that holds enough samples to make it cheaper, as the step's two ends (the knots
    ``knot_t``, ``knot_y``, ``knot_f``: time, state and rates; the samples are made from
    them when asked for, :class:`switchtwin.fast.dense.DenseStates`), ``out_source[i]`` then
    being the step's first knot: a step's knots cost two vectors (one if its start is
    already the last knot), a sample one.  ``knots`` (3,) int64 holds the knots stored
    (carried over calls), whether the last is this step's start, and the knots a full
    (or empty) buffer had no room for (their samples go into ``out_states``).  Returns (next index, last accepted step), or (-1, h) if
    the step fell below 1e-12 s, (-2, t) if more than ``max_steps`` steps were tried (t:
    where it stopped).  W (the local Jacobians and df/dt) is refreshed every
    ``jacobian_every`` accepted steps and after a rejected step; (I - gamma h W) is
    refactored only when W or h changes, and h is kept when it would grow by less than
    20 %.  ``stats`` accumulates steps, rejections, rhs and Jacobian evaluations, and (if
    it has LIMITED_ + 2 N entries) how many accepted steps each state limited, then how
    many rejections.  ``tableau`` is a method's table (:func:`w_method_table`) with its
    ``gamma``; ``exponent`` is 1 / (embedded order + 1), the step-size controller's, whose
    next step is ``safety`` error^-exponent times this one (within 0.2 and 4);
    ``filtered`` filters the error estimate through (I - gamma h W)^-1; ``forcing``: the
    stages use df/dt (a W-method may leave it out of W, keeping its order).

    State events: after each accepted step the drives' guards
    (:func:`switchtwin.equations.guards`, into ``guard_after``; ``guard_before`` holds
    them at the step's start) are checked; at the first crossing
    (:func:`switchtwin.equations.first_event`) the integration stops there, ``y`` is the
    state at the crossing and ``event`` (3,) is set to (guard, drive, time); else
    ``event[1]`` stays -1.

    Transitions (``transition_step`` > 0): a step in which a contact sets in or lets go
    (a sign change of :func:`switchtwin.equations.transitions`) is not accepted; it is
    taken again to end just past the change (its time estimated from the values at the
    step's ends, linearly), and the step after it starts at ``transition_step`` [s] at
    most, so that an impact is resolved from its first instant by the error control
    rather than straddled by a step whose error estimate cannot see it.  ``stats``
    counts these (the rejected ones among them too) in ``stats[TRANSITIONS_]``.
    """
    sw, work, fw = eq.borrow_packed(sw), eq.borrow_work(work), _borrow_factors(fw)
    mode, drifts, inputs = eq.borrowed(mode), eq.borrowed(drifts), eq.borrowed(inputs)
    y, out_times, out_states = eq.borrowed(y), eq.borrowed(out_times), eq.borrowed(out_states)
    out_source, knot_t, knot_y = eq.borrowed(out_source), eq.borrowed(knot_t), eq.borrowed(knot_y)
    knot_f, knots = eq.borrowed(knot_f), eq.borrowed(knots)
    rtol, atol, stats, stops = eq.borrowed(rtol), eq.borrowed(atol), eq.borrowed(stats), eq.borrowed(stops)
    tableau = eq.borrowed(tableau)
    guard_before, guard_after = eq.borrowed(guard_before), eq.borrowed(guard_after)
    guard_scratch, event = eq.borrowed(guard_scratch), eq.borrowed(event)
    event[0], event[1], event[2] = -1.0, -1.0, t0
    n = y.size
    n_stages = tableau.shape[0]
    f0, f1, ks, estimate = fw.f0, fw.f1, fw.ks, fw.estimate
    stage, y_new, f_t = fw.stage, fw.y_new, fw.f_t
    for i in range(n):
        estimate[i] = 0.0
    t = t0
    eq.rhs_and_jacobians(t, y, f0, sw, mode, drifts, inputs, work, half)
    stats[RHS_] += 1
    forced = forcing and eq.time_derivative(t, y, f0, f_t, sw, mode, drifts, inputs, work,
                                            half)
    stats[JACOBIANS_] += 1
    eq.guards(t, y, sw, mode, drifts, guard_before)
    watching = transition_step > 0.0
    n_trans = eq.CON_TRANSITIONS * sw.con_kind.size + eq.UNIT_TRANSITIONS * sw.unit_state.shape[0]
    trans_before, trans_after = np.empty(n_trans), np.empty(n_trans)
    trans_u, trans_v = np.empty(sw.dof_rail.size), np.empty(sw.dof_rail.size)
    if watching:
        eq.transitions(y, sw, mode, trans_u, trans_v, trans_before)
    transition_at = math.inf                      # a step aimed to end past a transition
    retargets = 0
    event_retargets = 0                           # retakes of a step to end past an event
    factored_mu = -1.0
    age = 0
    index = n_out
    knots[1] = 0                                  # a segment starts without a knot
    tried = 0
    stop = 0
    while t1 - t > 1e-12 * max(1.0, abs(t1)):
        tried += 1
        if tried > max_steps:
            return -2, t
        h = min(h, max_step)
        while stop < stops.size and stops[stop] <= t + 1e-12 * max(1.0, abs(t)):
            stop += 1
        target = t1
        if stop < stops.size and stops[stop] < t1:
            target = stops[stop]
        aimed = transition_at < target
        if aimed:
            target = transition_at
        last = t + h >= target - 1e-12 * max(1.0, abs(target))
        if last:
            h = target - t
        mu = gamma * h
        if mu != factored_mu:
            factor(mu, sw, work, fw, half)
            factored_mu = mu
        # The stages, in transformed variables (no products with W).
        for i in range(n_stages):
            g = tableau[i, T_GAMMA] * h
            rates = f0
            if i > 0:
                for m in range(n):
                    y_new[m] = y[m]
                for j in range(i):
                    a = h * tableau[i, T_A + j]
                    if a != 0.0:
                        for m in range(n):
                            y_new[m] += a * ks[j, m]
                eq.rhs(t + tableau[i, T_ALPHA] * h, y_new, f1, sw, mode, drifts, inputs,
                       work, half)
                stats[RHS_] += 1
                rates = f1
            if forced:
                for m in range(n):
                    stage[m] = rates[m] + g * f_t[m]
            else:
                for m in range(n):
                    stage[m] = rates[m]
            for j in range(i):
                c = tableau[i, T_A + n_stages + j]
                if c != 0.0:
                    for m in range(n):
                        stage[m] += c * ks[j, m]
            solve(mu, stage, ks[i], sw, work, fw, half)
        # The solution and its difference from the embedded one (filtered, if asked,
        # through (I - gamma h W)^-1 so that stiff, decaying components do not count).
        for m in range(n):
            y_new[m] = y[m]
            stage[m] = 0.0
        for j in range(n_stages):
            b = h * tableau[j, T_WEIGHT]
            e = h * tableau[j, T_ERROR]
            for m in range(n):
                y_new[m] += b * ks[j, m]
                stage[m] += e * ks[j, m]
        if filtered:
            solve(mu, stage, estimate, sw, work, fw, half)
        else:
            for m in range(n):
                estimate[m] = stage[m]
        error = 0.0
        worst = 0
        for i in range(n):
            scale = atol[i] + rtol[i] * max(abs(y[i]), abs(y_new[i]))
            e = abs(estimate[i]) / scale
            if e > error:
                error = e
                worst = i
        if not error <= 1.0:                      # also catches NaN
            stats[REJECTED_] += 1
            if stats.size > LIMITED_ + n + worst:
                stats[LIMITED_ + n + worst] += 1
            h *= max(0.2, safety * error ** -exponent) if error == error else 0.2
            if h < 1e-12:
                return -1, h
            if age > 0:
                forced = _fresh_w(t, y, f0, f_t, sw, mode, drifts, inputs, work, half,
                                  forcing, stats)
                age = 0
                factored_mu = -1.0
            continue
        t_new = target if last else t + h
        # A contact that sets in or lets go inside the step: take the step again to end
        # just past it (unless it was aimed there already, or the change is at its start).
        if watching:
            eq.transitions(y_new, sw, mode, trans_u, trans_v, trans_after)
            earliest = 2.0
            for i in range(n_trans):
                a, b = trans_before[i], trans_after[i]
                if (a > 0.0) != (b > 0.0):
                    fraction = a / (a - b) if a != b else 0.0
                    if fraction < earliest:
                        earliest = fraction
            span = t_new - t
            if (earliest < 1.0 and not (aimed and last and earliest >= 0.5) and retargets < 4
                    and earliest * span > 1e-9 * max(1.0, abs(t))):
                transition_at = t + min(1.0, earliest * 1.02 + 1e-3) * span
                retargets += 1
                stats[TRANSITIONS_] += 1
                continue
        stats[STEPS_] += 1
        if stats.size > LIMITED_ + worst:
            stats[LIMITED_ + worst] += 1
        passed = aimed and last                   # this step ended past a transition
        if passed or retargets >= 4:
            transition_at = math.inf
            retargets = 0
        # W is refreshed at the step's end: with its rates, in one pass over the parts.
        refresh = age + 1 >= jacobian_every
        if refresh:
            eq.rhs_and_jacobians(t_new, y_new, f1, sw, mode, drifts, inputs, work, half)
        else:
            eq.rhs(t_new, y_new, f1, sw, mode, drifts, inputs, work, half)
        stats[RHS_] += 1
        # State events: the first guard crossing in the step ends the integration there.
        span = t_new - t
        eq.guards(t_new, y_new, sw, mode, drifts, guard_after)
        fraction, drive, guard = eq.first_event(sw, mode, drifts, t, guard_before,
                                                guard_after, span, y, y_new, f0, f1,
                                                guard_scratch, stage)
        # An event inside the step: take the step again to end just past it, so that the
        # state at the event is integrated, not the step's Hermite cubic, whose end
        # slopes (the accelerations of stiff rail modes and contacts) bend it far from the
        # solution inside a long step; the crossing found again near that step's end is
        # then read off a cubic over a sliver of it.
        if (drive >= 0 and fraction < EVENT_NEAR_END and event_retargets < 4
                and fraction * span > 1e-9 * max(1.0, abs(t))):
            transition_at = t + min(1.0, fraction * (1.0 + EVENT_PAST) + EVENT_PAST) * span
            event_retargets += 1
            stats[TRANSITIONS_] += 1
            stats[STEPS_] -= 1                    # (counted as accepted above: not so)
            if stats.size > LIMITED_ + worst:
                stats[LIMITED_ + worst] -= 1
            if refresh:            # W back at the step's start, where the retake begins
                forced = _fresh_w(t, y, f0, f_t, sw, mode, drifts, inputs, work, half,
                                  forcing, stats)
                age = 0
                factored_mu = -1.0
            continue
        event_retargets = 0
        reach = t_new if drive < 0 else t + fraction * span
        # Dense output on (t, reach]: as samples, or as the step's knots.
        first, inside = index, 0
        while index < out_times.size and out_times[index] <= reach and out_times[index] < t1:
            if out_times[index] > t:
                inside += 1
            index += 1
        need = 1 if knots[1] == 1 else 2
        wanted = inside >= 2 * need
        if wanted and knot_t.size - knots[0] < need:
            knots[2] += need                     # no room: counted, written as samples
            wanted = False
        if wanted:
            if need == 2:
                _store_knot(knots[0], t, y, f0, knot_t, knot_y, knot_f)
                knots[0] += 1
            _store_knot(knots[0], t_new, y_new, f1, knot_t, knot_y, knot_f)
            knots[0] += 1
            knots[1] = 1
            for k in range(first, index):
                out_source[k] = knots[0] - 2
        else:
            knots[1] = 0
            for k in range(first, index):
                out_source[k] = -1
                if out_times[k] > t:
                    eq.hermite((out_times[k] - t) / span, span, y, y_new, f0, f1,
                               out_states[k])
        if drive >= 0:
            for i in range(n):
                y[i] = stage[i]
            event[0], event[1], event[2] = guard, drive, reach
            return index, h
        for d in range(guard_after.shape[0]):
            for k in range(guard_after.shape[1]):
                guard_before[d, k] = guard_after[d, k]
        if watching:
            for i in range(n_trans):
                trans_before[i] = trans_after[i]
        for i in range(n):
            y[i] = y_new[i]
            f0[i] = f1[i]
        t = t_new
        age += 1
        if refresh:
            forced = forcing and eq.time_derivative(t, y, f0, f_t, sw, mode, drifts, inputs,
                                                    work, half)
            stats[JACOBIANS_] += 1
            age = 0
            factored_mu = -1.0
        growth = min(4.0, max(0.2, safety * max(error, 1e-10) ** -exponent))
        if growth < 1.0 or growth > 1.2 or factored_mu < 0.0:
            h *= growth
        if passed and watching:                   # (an event's retake caps nothing)
            h = min(h, transition_step)
    return index, h
