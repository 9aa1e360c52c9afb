"""Compiled residual and tangent kernels of the geometrically-exact beam in a moving frame.

The element integrals of Eq. (3) are sums over integration points. Each point sees only a few
interpolated quantities, so its contribution is a small *point function*:

* stiffness point (Q_stif): inputs Ψ, Ψ', R'_A; outputs the generalized forces conjugate to
  δR' (C^{AB} F), δΨ (Tᵀ C0 (F × e) + A1(Ψ, Ψ')ᵀ C0 M) and δΨ' (Tᵀ C0 M), with F, M the section
  force and moment, e = C^{BA} R' and γ = e − e0, κ = C0ᵀ T Ψ' (FORMULATION.md 1.3, with the section
  frame C^{AB} = R(Ψ) C0 so that Ψ = 0 is the undeformed state);
* inertia point (M η̈ + Q_gyr, and gravity through the apparent acceleration v̇_A − g_A): inputs R,
  Ψ, their rates and accelerations, β, β̇; outputs the d'Alembert forces on δR, δΨ and on the
  rigid-body virtual displacements of A (total force and moment about A's origin, in A);
* nodal load point: follower / body-frame loads, with optional offsets.

Tangents are complex-step derivatives of the point functions (exact to round-off). A direction
perturbs a nodal variable together with its rate and acceleration, weighted by the Newmark factors
(c0, c1, c2) = (1, γ/(βΔt), 1/(βΔt²)), so one pass gives the iteration matrix K + c1 C + c2 M;
(1, 0, 0), (0, 1, 0), (0, 0, 1) give K, C and M separately. The point Jacobians are then spread
onto node-pair 6x6 blocks with the shape functions, so the cost does not grow with element order.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from flexgym.rotations import (
    cross,
    rotation_matrix,
    tangent_operator,
    tangent_operator_derivative,
)
from flexgym.smallmat import mm, mtm, mtv, mv

_H = 1e-30  # complex-step size: no subtractive cancellation, so any tiny h is exact


@njit(cache=True)
def stiffness_point(psi, dpsi, dr, c0, e0, s):
    """Generalized elastic forces at one point: (g_R', g_Ψ, g_Ψ') and the strains (γ, κ)."""
    rm = rotation_matrix(psi)
    t = tangent_operator(psi)
    cab = mm(rm, c0)
    e = mtv(cab, dr)
    kap = mtv(c0, mv(t, dpsi))
    eps = np.empty(6, dtype=e.dtype)
    eps[:3] = e - e0
    eps[3:] = kap
    sig = mv(s, eps)
    f = sig[:3].copy()
    m = sig[3:].copy()
    c0m = mv(c0, m)
    g_rp = mv(cab, f)
    g_psip = mtv(t, c0m)
    g_psi = mtv(t, mv(c0, cross(f, e))) + mtv(tangent_operator_derivative(psi, dpsi), c0m)
    return g_rp, g_psi, g_psip, eps


@njit(cache=True)
def section_velocities(r, psi, rd, psid, v, w, c0):
    """Sectional inertial velocities V_B, Ω_B (Eq. 2) and the frame quantities reused by callers."""
    rm = rotation_matrix(psi)
    t = tangent_operator(psi)
    cab = mm(rm, c0)
    vb = mtv(cab, rd + v + cross(w, r))
    wrel = mtv(c0, mv(t, psid))
    ob = wrel + mtv(cab, w)
    return vb, ob, wrel, cab, rm, t


@njit(cache=True)
def inertia_point(r, psi, rd, psid, rdd, psidd, v, w, vd, wd, c0, mmat):
    """d'Alembert forces of a section (per unit length) or of a lumped mass.

    Returns (g_R, g_Ψ, f_A, m_A): the generalized forces on δR and δΨ and the force and moment about
    the origin of A (in A) on the rigid-body virtual motion. ``vd`` is the apparent acceleration
    v̇_A − g_A, so gravity is included exactly, CG offsets and rotations of the section too.
    """
    vb, ob, wrel, cab, rm, t = section_velocities(r, psi, rd, psid, v, w, c0)
    # time derivatives of V_B and Ω_B (C^{BA}' = −(Ω_rel)~ C^{BA})
    vbd = -cross(wrel, vb) + mtv(cab, rdd + vd + cross(wd, r) + cross(w, rd))
    obd = (
        mtv(c0, mv(tangent_operator_derivative(psi, psid), psid) + mv(t, psidd))
        - cross(wrel, mtv(cab, w))
        + mtv(cab, wd)
    )
    p = mv(mmat[:3, :3], vb) + mv(mmat[:3, 3:], ob)
    h = mv(mmat[3:, :3], vb) + mv(mmat[3:, 3:], ob)
    pd = mv(mmat[:3, :3], vbd) + mv(mmat[:3, 3:], obd)
    hd = mv(mmat[3:, :3], vbd) + mv(mmat[3:, 3:], obd)
    fb = pd + cross(ob, p)
    mb = hd + cross(ob, h) + cross(vb, p)
    g_r = mv(cab, fb)
    g_psi = mtv(t, mv(c0, mb))
    m_a = cross(r, g_r) + mv(cab, mb)
    return g_r, g_psi, g_r, m_a


@njit(cache=True)
def nodal_load_point(r, psi, f_fol, m_fol, f_body, m_body, offset):
    """Generalized forces of nodal loads (to be subtracted from the residual).

    Follower loads (f_fol, m_fol) are given in the node's rotating frame (rotated by R(Ψ) from the
    undeformed A-aligned axes); body loads in A. Both act at ``offset`` from the node, in the node
    frame. Virtual work: δθ_material = T δΨ, δθ_A = Tᵀ δΨ.
    """
    rm = rotation_matrix(psi)
    t = tangent_operator(psi)
    m_mat = m_fol + cross(offset, f_fol)
    m_a = m_body + cross(mv(rm, offset), f_body)
    q_r = mv(rm, f_fol) + f_body
    q_psi = mtv(t, m_mat) + mv(t, m_a)
    mom = cross(r, q_r) + mv(rm, m_mat) + m_a
    return q_r, q_psi, q_r, mom


@njit(cache=True)
def branch_shift(psi, ref):
    """Integer k such that Ψ(1 + 2πk/φ) is the representative of R(Ψ) closest to ``ref``."""
    phi = np.sqrt(psi[0] ** 2 + psi[1] ** 2 + psi[2] ** 2)
    if phi < 1e-8:
        return 0
    k = np.round(
        ((psi[0] * ref[0] + psi[1] * ref[1] + psi[2] * ref[2]) / phi - phi) / (2.0 * np.pi)
    )
    return int(k)


@njit(cache=True)
def _shifted(psi, k):
    # Ψ(1 + 2πk/φ) and its Jacobian ∂/∂Ψ (nodal values are real here)
    if k == 0:
        return psi.copy(), np.eye(3)
    phi = np.sqrt(psi[0] ** 2 + psi[1] ** 2 + psi[2] ** 2)
    jac = (1.0 + 2.0 * np.pi * k / phi) * np.eye(3) - 2.0 * np.pi * k * np.outer(psi, psi) / phi**3
    return psi * (1.0 + 2.0 * np.pi * k / phi), jac


@njit(cache=True)
def _gather(nodes, nn, pos, rot, rd, psid, rdd, psidd):
    """Nodal values of one point's nodes, the CRVs moved onto the first node's branch."""
    lr = np.zeros((3, 3))
    lp = np.zeros((3, 3))
    lrd = np.zeros((3, 3))
    lpd = np.zeros((3, 3))
    lrdd = np.zeros((3, 3))
    lpdd = np.zeros((3, 3))
    jac = np.zeros((3, 3, 3))
    for a in range(nn):
        n = nodes[a]
        lr[a] = pos[n]
        k = branch_shift(rot[n], rot[nodes[0]]) if a > 0 else 0
        lp[a], jac[a] = _shifted(rot[n], k)
        lrd[a] = rd[n]
        lrdd[a] = rdd[n]
        lpd[a] = mv(jac[a], psid[n])
        lpdd[a] = mv(jac[a], psidd[n])
    return lr, lp, lrd, lpd, lrdd, lpdd, jac


@njit(cache=True)
def _interp(vals, w, nn):
    out = np.zeros(3, dtype=vals.dtype)
    for a in range(nn):
        out += w[a] * vals[a]
    return out


@njit(cache=True)
def _add_block(blocks, bid, i0, j0, mat, scale):
    # blocks[bid, i0:i0+3, j0:j0+3] += scale * mat (skip absent blocks)
    if bid < 0:
        return
    for i in range(3):
        for j in range(3):
            blocks[bid, i0 + i, j0 + j] += scale * mat[i, j]


@njit(cache=True)
def assemble(
    pos,
    rot,
    rd,
    psid,
    rdd,
    psidd,
    beta,
    betad_app,
    node_dof,
    sp_nodes,
    sp_nn,
    sp_n,
    sp_dn,
    sp_wj,
    sp_c0,
    sp_e0,
    sp_s,
    mp_nodes,
    mp_nn,
    mp_n,
    mp_wj,
    mp_c0,
    mp_m,
    ld_nodes,
    ld_ffol,
    ld_mfol,
    ld_fbody,
    ld_mbody,
    ld_off,
    blk_pair_sp,
    blk_pair_mp,
    blk_rig_row_mp,
    blk_rig_col_mp,
    blk_rr,
    blk_node_ld,
    blk_rig_row_ld,
    factors,
    with_inertia,
    with_jacobian,
    residual,
    blocks,
):
    """Residual r = Q_inert + Q_stif − Q_ext (structural rows, then 6 rigid rows) and, optionally,
    the 6x6 blocks of ∂r/∂(q, β) combined with ``factors`` = (c0, c1, c2).

    ``betad_app`` is the apparent frame acceleration [v̇_A − g_A; ω̇_A]. ``residual`` (n_s + 6) and
    ``blocks`` (n_blocks, 6, 6) are zeroed and filled in place. Block ids < 0 are not stored (e.g.
    the rigid rows of a clamped analysis).
    """
    residual[:] = 0.0
    if with_jacobian:
        blocks[:] = 0.0
    ns = residual.shape[0] - 6
    c0f, c1f, c2f = factors[0], factors[1], factors[2]
    h = _H

    # ---- stiffness points --------------------------------------------------------------------
    for p in range(sp_nodes.shape[0]):
        nn = sp_nn[p]
        nodes = sp_nodes[p]
        lr, lp, lrd, lpd, lrdd, lpdd, jac = _gather(nodes, nn, pos, rot, rd, psid, rdd, psidd)
        n = sp_n[p]
        dn = sp_dn[p]
        wj = sp_wj[p]
        psi = _interp(lp, n, nn)
        dpsi = _interp(lp, dn, nn)
        dr = _interp(lr, dn, nn)
        g_rp, g_psi, g_psip, _ = stiffness_point(psi, dpsi, dr, sp_c0[p], sp_e0[p], sp_s[p])
        for a in range(nn):
            d = node_dof[nodes[a]]
            if d < 0:
                continue
            # Ψ rows of a node moved to another branch pick up Jᵀ (chain rule)
            rpsi = mtv(jac[a], n[a] * g_psi + dn[a] * g_psip)
            for i in range(3):
                residual[d + i] += wj * dn[a] * g_rp[i]
                residual[d + 3 + i] += wj * rpsi[i]
        if not with_jacobian:
            continue
        # point Jacobian: columns 0-2 ∂/∂Ψ, 3-5 ∂/∂Ψ', 6-8 ∂/∂R'; rows g_R', g_Ψ, g_Ψ'
        jp = np.zeros((9, 9))
        for col in range(9):
            cp = psi.astype(np.complex128)
            cdp = dpsi.astype(np.complex128)
            cdr = dr.astype(np.complex128)
            if col < 3:
                cp[col] += 1j * h
            elif col < 6:
                cdp[col - 3] += 1j * h
            else:
                cdr[col - 6] += 1j * h
            a1, a2, a3, _ = stiffness_point(cp, cdp, cdr, sp_c0[p], sp_e0[p], sp_s[p])
            for i in range(3):
                jp[i, col] = a1[i].imag / h
                jp[3 + i, col] = a2[i].imag / h
                jp[6 + i, col] = a3[i].imag / h
        for a in range(nn):
            for b in range(nn):
                bid = blk_pair_sp[p, a, b]
                if bid < 0:
                    continue
                s = c0f * wj
                # rows R_a: dn_a g_R'; rows Ψ_a: n_a g_Ψ + dn_a g_Ψ'
                krr = dn[a] * dn[b] * jp[0:3, 6:9]
                krp = dn[a] * (n[b] * jp[0:3, 0:3] + dn[b] * jp[0:3, 3:6])
                kpr = (n[a] * jp[3:6, 6:9] + dn[a] * jp[6:9, 6:9]) * dn[b]
                kpp = n[a] * (n[b] * jp[3:6, 0:3] + dn[b] * jp[3:6, 3:6]) + dn[a] * (
                    n[b] * jp[6:9, 0:3] + dn[b] * jp[6:9, 3:6]
                )
                _add_block(blocks, bid, 0, 0, krr, s)
                _add_block(blocks, bid, 0, 3, mm(krp, jac[b]), s)
                _add_block(blocks, bid, 3, 0, mtm(jac[a], kpr), s)
                _add_block(blocks, bid, 3, 3, mm(mtm(jac[a], kpp), jac[b]), s)

    # ---- inertia points (distributed and lumped masses, gravity) -------------------------------
    if with_inertia:
        v = beta[:3].copy()
        w = beta[3:].copy()
        vd = betad_app[:3].copy()
        wd = betad_app[3:].copy()
        for p in range(mp_nodes.shape[0]):
            nn = mp_nn[p]
            nodes = mp_nodes[p]
            lr, lp, lrd, lpd, lrdd, lpdd, jac = _gather(nodes, nn, pos, rot, rd, psid, rdd, psidd)
            n = mp_n[p]
            wj = mp_wj[p]
            x = np.empty((6, 3))
            x[0] = _interp(lr, n, nn)
            x[1] = _interp(lp, n, nn)
            x[2] = _interp(lrd, n, nn)
            x[3] = _interp(lpd, n, nn)
            x[4] = _interp(lrdd, n, nn)
            x[5] = _interp(lpdd, n, nn)
            g_r, g_psi, f_a, m_a = inertia_point(
                x[0], x[1], x[2], x[3], x[4], x[5], v, w, vd, wd, mp_c0[p], mp_m[p]
            )
            for a in range(nn):
                d = node_dof[nodes[a]]
                if d < 0:
                    continue
                rpsi = mtv(jac[a], g_psi)
                for i in range(3):
                    residual[d + i] += wj * n[a] * g_r[i]
                    residual[d + 3 + i] += wj * n[a] * rpsi[i]
            for i in range(3):
                residual[ns + i] += wj * f_a[i]
                residual[ns + 3 + i] += wj * m_a[i]
            if not with_jacobian:
                continue
            # columns 0-5: (R, Ψ) values (with rates); 6-11: (v, ω) with rates; rows g_R, g_Ψ, f, m
            jp = np.zeros((12, 12))
            for col in range(12):
                cx = x.astype(np.complex128)
                cv = v.astype(np.complex128)
                cw = w.astype(np.complex128)
                cvd = vd.astype(np.complex128)
                cwd = wd.astype(np.complex128)
                if col < 6:
                    var = col // 3  # 0: R, 1: Ψ
                    i = col % 3
                    cx[var, i] += 1j * h * c0f
                    cx[2 + var, i] += 1j * h * c1f
                    cx[4 + var, i] += 1j * h * c2f
                elif col < 9:
                    cv[col - 6] += 1j * h * c1f
                    cvd[col - 6] += 1j * h * c2f
                else:
                    cw[col - 9] += 1j * h * c1f
                    cwd[col - 9] += 1j * h * c2f
                a1, a2, a3, a4 = inertia_point(
                    cx[0], cx[1], cx[2], cx[3], cx[4], cx[5], cv, cw, cvd, cwd, mp_c0[p], mp_m[p]
                )
                for i in range(3):
                    jp[i, col] = a1[i].imag / h
                    jp[3 + i, col] = a2[i].imag / h
                    jp[6 + i, col] = a3[i].imag / h
                    jp[9 + i, col] = a4[i].imag / h
            for a in range(nn):
                for b in range(nn):
                    bid = blk_pair_mp[p, a, b]
                    s = wj * n[a] * n[b]
                    _add_block(blocks, bid, 0, 0, jp[0:3, 0:3], s)
                    _add_block(blocks, bid, 0, 3, mm(jp[0:3, 3:6], jac[b]), s)
                    _add_block(blocks, bid, 3, 0, mtm(jac[a], jp[3:6, 0:3]), s)
                    _add_block(blocks, bid, 3, 3, mm(mtm(jac[a], jp[3:6, 3:6]), jac[b]), s)
                # rigid row (forces on A) vs node b, and node a rows vs rigid columns
                bid = blk_rig_row_mp[p, a]
                s = wj * n[a]
                _add_block(blocks, bid, 0, 0, jp[6:9, 0:3], s)
                _add_block(blocks, bid, 0, 3, mm(jp[6:9, 3:6], jac[a]), s)
                _add_block(blocks, bid, 3, 0, jp[9:12, 0:3], s)
                _add_block(blocks, bid, 3, 3, mm(jp[9:12, 3:6], jac[a]), s)
                bid = blk_rig_col_mp[p, a]
                _add_block(blocks, bid, 0, 0, jp[0:3, 6:9], s)
                _add_block(blocks, bid, 0, 3, jp[0:3, 9:12], s)
                _add_block(blocks, bid, 3, 0, mtm(jac[a], jp[3:6, 6:9]), s)
                _add_block(blocks, bid, 3, 3, mtm(jac[a], jp[3:6, 9:12]), s)
            _add_block(blocks, blk_rr, 0, 0, jp[6:9, 6:9], wj)
            _add_block(blocks, blk_rr, 0, 3, jp[6:9, 9:12], wj)
            _add_block(blocks, blk_rr, 3, 0, jp[9:12, 6:9], wj)
            _add_block(blocks, blk_rr, 3, 3, jp[9:12, 9:12], wj)

    # ---- nodal loads ---------------------------------------------------------------------------
    for k in range(ld_nodes.shape[0]):
        node = ld_nodes[k]
        q_r, q_psi, f_a, m_a = nodal_load_point(
            pos[node], rot[node], ld_ffol[k], ld_mfol[k], ld_fbody[k], ld_mbody[k], ld_off[k]
        )
        d = node_dof[node]
        if d >= 0:
            for i in range(3):
                residual[d + i] -= q_r[i]
                residual[d + 3 + i] -= q_psi[i]
        for i in range(3):
            residual[ns + i] -= f_a[i]
            residual[ns + 3 + i] -= m_a[i]
        if not with_jacobian:
            continue
        jp = np.zeros((12, 6))
        for col in range(6):
            cr = pos[node].astype(np.complex128)
            cp = rot[node].astype(np.complex128)
            if col < 3:
                cr[col] += 1j * h
            else:
                cp[col - 3] += 1j * h
            a1, a2, a3, a4 = nodal_load_point(
                cr, cp, ld_ffol[k], ld_mfol[k], ld_fbody[k], ld_mbody[k], ld_off[k]
            )
            for i in range(3):
                jp[i, col] = -a1[i].imag / h
                jp[3 + i, col] = -a2[i].imag / h
                jp[6 + i, col] = -a3[i].imag / h
                jp[9 + i, col] = -a4[i].imag / h
        bid = blk_node_ld[k]
        _add_block(blocks, bid, 0, 0, jp[0:3, 0:3], c0f)
        _add_block(blocks, bid, 0, 3, jp[0:3, 3:6], c0f)
        _add_block(blocks, bid, 3, 0, jp[3:6, 0:3], c0f)
        _add_block(blocks, bid, 3, 3, jp[3:6, 3:6], c0f)
        bid = blk_rig_row_ld[k]
        _add_block(blocks, bid, 0, 0, jp[6:9, 0:3], c0f)
        _add_block(blocks, bid, 0, 3, jp[6:9, 3:6], c0f)
        _add_block(blocks, bid, 3, 0, jp[9:12, 0:3], c0f)
        _add_block(blocks, bid, 3, 3, jp[9:12, 3:6], c0f)


@njit(cache=True)
def point_strains(pos, rot, sp_nodes, sp_nn, sp_n, sp_dn, sp_c0, sp_e0, sp_s):
    """Strains ε = (γ, κ) and stress resultants (F, M) in B at every stiffness point."""
    npt = sp_nodes.shape[0]
    eps = np.zeros((npt, 6))
    sig = np.zeros((npt, 6))
    dummy = np.zeros((pos.shape[0], 3))
    for p in range(npt):
        nn = sp_nn[p]
        lr, lp, _, _, _, _, _ = _gather(sp_nodes[p], nn, pos, rot, dummy, dummy, dummy, dummy)
        psi = _interp(lp, sp_n[p], nn)
        dpsi = _interp(lp, sp_dn[p], nn)
        dr = _interp(lr, sp_dn[p], nn)
        _, _, _, e = stiffness_point(psi, dpsi, dr, sp_c0[p], sp_e0[p], sp_s[p])
        eps[p] = e
        sig[p] = mv(sp_s[p], e)
    return eps, sig


@njit(cache=True)
def point_momenta(pos, rot, rd, psid, beta, mp_nodes, mp_nn, mp_n, mp_wj, mp_c0, mp_m):
    """Kinetic energy and linear / angular momentum about A's origin, in A (Σ over mass points)."""
    ke = 0.0
    lin = np.zeros(3)
    ang = np.zeros(3)
    v = beta[:3].copy()
    w = beta[3:].copy()
    for p in range(mp_nodes.shape[0]):
        nn = mp_nn[p]
        lr, lp, lrd, lpd, _, _, _ = _gather(mp_nodes[p], nn, pos, rot, rd, psid, rd, psid)
        n = mp_n[p]
        r = _interp(lr, n, nn)
        vb, ob, _, cab, _, _ = section_velocities(
            r, _interp(lp, n, nn), _interp(lrd, n, nn), _interp(lpd, n, nn), v, w, mp_c0[p]
        )
        vel = np.empty(6)
        vel[:3] = vb
        vel[3:] = ob
        mom = mv(mp_m[p], vel)
        ke += 0.5 * mp_wj[p] * np.sum(vel * mom)
        pa = mv(cab, mom[:3])
        lin += mp_wj[p] * pa
        ang += mp_wj[p] * (cross(r, pa) + mv(cab, mom[3:]))
    return ke, lin, ang
