"""Linear-flexible / nonlinear-rigid (modal) and mean-axes structures against the nonlinear beam.

References: the nonlinear beam they linearize (a linearization must reproduce it to second order
in the elastic amplitude), exact algebraic identities of the tensors (Eq. 9, formulation 2.4), the
block structure of Eq. (5) (formulation 2.3) and the closed-form rigid-body motion of the FMB
(docs/formulation.md 3.4).
"""

import numpy as np
import pytest

from flexgym.aircraft.fmb import build_fmb, fmb_loads, rigid_body_closed_form, tip_displacement
from flexgym.structure import (
    BeamState,
    NewmarkIntegrator,
    NodalLoads,
    Section,
    StructureBuilder,
    solve_static,
)
from flexgym.structure.modal import ModalIntegrator, ModalModel
from flexgym.structure.perturbation import PerturbedMatrices


@pytest.fixture(scope="module")
def fmb12():
    model, info = build_fmb(50.0, 12)
    return model, info, ModalModel.build(model, n_elastic=model.n_struct)


def test_tensors_reproduce_direct_projection(fmb12):
    # Eq. (9): Φᵀ C(β) Φ = c_ilr β_r and Φᵀ (K(β) − K_stif) Φ = k_ilrs β_r β_s at random β;
    # tolerances: 1e-12 relative (C, linear sampling); 1e-6 relative to the gyroscopic part (K,
    # polarization subtracts K_stif ~ 1e8 times larger, so ε |K_stif|/|K_gyr| is the floor)
    model, _, mm = fmb12
    pm = PerturbedMatrices(model)
    rng = np.random.default_rng(3)
    for _ in range(3):
        beta = rng.normal(size=6)
        c = mm.phi.T @ pm.damping(beta) @ mm.phi
        assert np.abs(c - mm.tensors.damping(beta)).max() < 1e-12 * np.abs(c).max()
        kg = mm.phi.T @ (pm.stiffness(beta) - pm.stiffness0) @ mm.phi
        kt = mm.tensors.stiffness(beta) - mm.tensors.k_stif
        assert np.abs(kg - kt).max() < 1e-6 * np.abs(kg).max()


def test_damping_reproduces_rigid_gyroscopic_forces(fmb12):
    # formulation 2.1: C(η̄, β)[0; β] equals the gyroscopic forces of the rigid motion β, i.e. the
    # residual of the beam at rest in A moving with β (no acceleration, no loads)
    model, _, _ = fmb12
    pm = PerturbedMatrices(model)
    from flexgym.structure.assembly import Assembler

    beta = np.array([1.0, -0.5, 0.2, 0.1, 0.3, -0.2])
    st = BeamState.undeformed(model.nodes0)
    st.beta = beta
    asm = Assembler(model)
    r = asm.evaluate(st, NodalLoads(model.n_nodes), np.zeros(3), jacobian=False).copy()
    # minus the β-independent part: the elastic forces' round-off (ε·EA ~ 1e-6) at η̄
    r -= asm.evaluate(BeamState.undeformed(model.nodes0), NodalLoads(model.n_nodes),
                      np.zeros(3), jacobian=False)  # fmt: skip
    v = np.zeros(model.n_dof)
    v[-6:] = beta
    assert np.allclose(pm.damping(beta) @ v, r, atol=1e-10 * np.abs(r).max())


def deformed_free_wing():
    # free-flying straight wing deformed statically by tip follower moments to ~25% of its span
    sec = Section.from_properties(1e7, 1e7, 1e7, 1e4, 2e4, 4e6, 0.75, [0.1, 1e-3, 0.1])
    b = StructureBuilder()
    root = b.add_node([0, 0, 0])
    right = b.add_straight_beam(root, [0, 16, 0], 8, sec, [1, 0, 0])
    left = b.add_straight_beam(root, [0, -16, 0], 8, sec, [1, 0, 0])
    b.add_lumped_mass(root, 50.0)
    b.clamp(root)
    model = b.build()
    loads = NodalLoads(model.n_nodes)
    loads.follower_moment[right[-1]] = [1.5e3, 0, 0]
    loads.follower_moment[left[-1]] = [-1.5e3, 0, 0]
    eq = solve_static(model, loads, n_load_steps=4).state
    return model, eq, right


def test_free_modes_separate_rigid_and_elastic_on_deformed_structure():
    # Eq. (5) about a strongly deformed η̄: rigid modes have zero stiffness, elastic ones are
    # M-orthogonal to them and mass-normalized (round-off: 1e-10 relative)
    model, eq, right = deformed_free_wing()
    tip = eq.pos[right[-1]]
    assert abs(tip[2]) > 0.25 * 16 * 0.9  # the equilibrium really is ~25% of the span
    mm = ModalModel.build(model, n_elastic=12, equilibrium=eq)
    pm = PerturbedMatrices(model, eq)
    gram = mm.phi.T @ pm.mass @ mm.phi
    ne = mm.n_elastic
    assert np.allclose(gram[:ne, :ne], np.eye(ne), atol=1e-10)
    assert np.abs(gram[:ne, ne:]).max() < 1e-10 * np.abs(gram[ne:, ne:]).max()
    assert np.abs(pm.stiffness0 @ mm.phi[:, ne:]).max() == 0.0
    assert np.all(np.diff(mm.frequencies) >= 0) and mm.frequencies[0] > 0.5


def run(model, integ, info, steps):
    integ.initialize(BeamState.undeformed(model.nodes0))
    out = []
    integ.run(steps, callback=lambda s: out.append(np.r_[tip_displacement(model, info, s), s.beta]))
    return np.array(out)


def test_modal_error_is_second_order_in_amplitude(record):
    # FMB (12 elements, p_R = 1, 20 s): with all modes, |modal − nonlinear| of the tip
    # displacement scales with amplitude² (amplitude ∝ 1/σ): doubling σ must cut it by > 3
    # (measured 4.0); and the relative error stays below 0.2% at σ = 50
    errs, amps = [], []
    for sigma in (25.0, 50.0):
        model, info = build_fmb(sigma, 12)
        loads = fmb_loads(model, info, 1.0)
        nl = run(model, NewmarkIntegrator(model, 0.1, loads=loads, free_flying=True), info, 200)
        mm = ModalModel.build(model, n_elastic=model.n_struct)
        md = run(model, ModalIntegrator(mm, 0.1, loads=loads), info, 200)
        amps.append(np.abs(nl[:, :3]).max())
        errs.append(np.abs(md[:, :3] - nl[:, :3]).max())
    record(
        "FMB modal vs nonlinear: error ratio when the amplitude halves",
        errs[0] / errs[1],
        4.0,
        "> 3 (second order)",
        "nonlinear beam it linearizes",
        passed=errs[0] / errs[1] > 3.0,
        kind="verification",
    )
    assert errs[0] / errs[1] > 3.0, errs
    assert errs[1] / amps[1] < 2e-3


def test_modal_error_falls_with_modes(fmb12):
    # truncation: 6, 18 and all elastic modes on the σ = 50 FMB, error against the nonlinear
    model, info, mm_all = fmb12
    loads = fmb_loads(model, info, 1.0)
    nl = run(model, NewmarkIntegrator(model, 0.1, loads=loads, free_flying=True), info, 150)
    errs = []
    for ne in (6, 18, model.n_struct):
        mm = ModalModel.build(model, n_elastic=ne) if ne != model.n_struct else mm_all
        md = run(model, ModalIntegrator(mm, 0.1, loads=loads), info, 150)
        errs.append(np.abs(md[:, :3] - nl[:, :3]).max())
    assert errs[0] > errs[1] > errs[2], errs


@pytest.mark.parametrize("fidelity", ["nonlinear", "modal", "mean-axes"])
def test_rigid_limit_follows_closed_form(fidelity, record):
    # very stiff FMB (σ = 1e5): speed v = F_T' t²/(2m) and vertical velocity −F_G' t²/(2m) of the
    # rigid body (docs/formulation.md 3.4) within 0.5% at t = 20 s, for all three fidelities
    model, info = build_fmb(1e5, 12)
    loads = fmb_loads(model, info, 1.0)
    if fidelity == "nonlinear":
        integ = NewmarkIntegrator(model, 0.1, loads=loads, free_flying=True)
    else:
        integ = ModalIntegrator(ModalModel.build(model, 6), 0.1, loads=loads, structure=fidelity)
    out = run(model, integ, info, 200)
    ref = rigid_body_closed_form(np.array([20.0]), info.mass, 1.0)
    record(
        f"FMB rigid limit ({fidelity}): speed at 20 s",
        np.linalg.norm(out[-1, 3:5]),
        ref["v"][0],
        5e-3,
        "closed form v = F_T' t^2/(2m) (docs/formulation.md 3.4)",
        unit="m/s",
        kind="validation",
    )
    assert abs(np.linalg.norm(out[-1, 3:5]) / ref["v"][0] - 1) < 5e-3
    assert abs(out[-1, 5] / ref["v_z"][0] - 1) < 5e-3


def test_save_and_reload(tmp_path, fmb12):
    model, _, mm = fmb12
    path = tmp_path / "fmb_modes.npz"
    mm.save(path)
    back = ModalModel.load(path, model)
    assert np.array_equal(back.phi, mm.phi)
    assert np.array_equal(back.tensors.k_gyr, mm.tensors.k_gyr)
    other, _ = build_fmb(50.0, 18)
    with pytest.raises(ValueError, match="different structure"):
        ModalModel.load(path, other)


def test_compiled_load_free_step_matches_general_path(fmb12):
    # the compiled Newton loop (no loads) and the general path (a load callable returning zero
    # loads) solve the same equations: states agree to round-off after 50 spinning steps
    model, _, mm = fmb12
    st0 = BeamState.undeformed(model.nodes0)
    st0.beta = np.array([5.0, 0.0, -1.0, 0.2, 0.1, -0.3])
    out = []
    for loads in (None, lambda t, st: NodalLoads(model.n_nodes)):
        integ = ModalIntegrator(mm, 0.1, loads=loads)
        integ.initialize(st0)
        integ.run(50)
        out.append((integ.y.copy(), integ.state.quat.copy(), integ.state.position_g.copy()))
    for a, b in zip(*out):
        assert np.allclose(a, b, rtol=1e-10, atol=1e-12)


def test_newton_restarted_from_a_previous_pass_converges_to_the_same_step(fmb12):
    """Reference: the same step solved from the predictor. A coupling pass restarts the modal
    Newton from the previous pass's solution (newton_guess) under slightly changed loads; it
    must reach the same state (to the Newton tolerance, 1e-10 of the displacement scale) in
    fewer iterations. Loads: a dead force at the tip plus a follower force proportional to the
    tip displacement (state dependent, so Newton iterates on them)."""
    model, _, mm = fmb12
    tip = model.n_nodes - 1

    def loads_scaled(scale):
        def loads(t, st):
            out = NodalLoads(model.n_nodes)
            out.dead_force[tip] = [0.0, 0.0, 400.0 * scale]
            out.follower_force[tip] = 2e3 * (st.pos[tip] - model.nodes0[tip])
            return out

        return loads

    st0 = BeamState.undeformed(model.nodes0)
    st0.beta = np.array([5.0, 0.0, -1.0, 0.2, 0.1, -0.3])
    integ = ModalIntegrator(mm, 0.1, loads=loads_scaled(1.0))
    integ.initialize(st0)
    integ.run(3)
    cp = integ.checkpoint()
    integ.step()  # the first pass
    guess = integ.newton_guess()
    out = []
    for g in (None, guess):  # the second pass, loads 1 % changed, from the predictor / the guess
        integ.restore(cp)
        integ.loads = loads_scaled(1.01)
        integ.step(guess=g)
        out.append((integ.y.copy(), integ.u.copy(), integ.last_iterations))
    (y_ref, u_ref, it_ref), (y, u, it) = out
    assert np.abs(y - y_ref).max() <= 1e-10 * (1.0 + np.abs(y_ref).max())
    assert np.abs(u - u_ref).max() <= 1e-8 * (1.0 + np.abs(u_ref).max())
    assert it < it_ref, (it, it_ref)


def test_small_lu_solves_like_lapack_with_row_swaps():
    """lu_factor_small / lu_solve_small against numpy's LAPACK solve (reference) on matrices
    that need row swaps; tolerance: round-off of a condition number ~1e2 (1e-12)."""
    from flexgym.structure.modal_kernels import lu_factor_small, lu_solve_small

    rng = np.random.default_rng(3)
    for n in (2, 6, 26):
        a = rng.normal(size=(n, n))
        a[[0, n - 1]] = a[[n - 1, 0]] * 1e-3  # small pivots on top: swaps are needed
        b = rng.normal(size=n)
        lu, piv = lu_factor_small(a)
        assert np.any(piv != np.arange(n))
        x = lu_solve_small(lu, piv, b)
        assert np.allclose(x, np.linalg.solve(a, b), rtol=1e-12, atol=1e-12), n


def _spinning_step(fmb12, factors):
    from flexgym.structure.modal_kernels import modal_newmark_solve

    model, _, mm = fmb12
    st0 = BeamState.undeformed(model.nodes0)
    st0.beta = np.array([5.0, 0.0, -1.0, 0.2, 0.1, -0.3])
    integ = ModalIntegrator(mm, 0.1)
    integ.initialize(st0)
    z = np.zeros((integ.modal.n_modes,) * 2)
    return modal_newmark_solve(
        integ.mass, integ.rates, integ.k_stif, integ.phi_r, integ.f0, np.zeros(len(integ.y)),
        integ.y, integ.u, integ.a, 0.1, integ.gamma, integ.beta_n, 1e-10, 30, z, z,
        np.empty(0), *factors,
    )  # fmt: skip


def test_kept_iteration_matrix_gives_the_newton_step(fmb12):
    """The Newmark solve keeps its iteration matrix while Newton contracts fast and refreshes it
    otherwise. Started from the factors of a wrong matrix (half the true one: contraction 0.5),
    or from the right ones, it must reach the step of a fresh start to round-off (1e-13 of the
    state's scale; reference: the fresh solve, whose first iteration factors the true matrix)."""
    from flexgym.structure.modal_kernels import lu_factor_small

    y, u, a, it, lu, piv = _spinning_step(fmb12, (np.empty((0, 0)), np.empty(0, np.int64)))
    assert it > 0
    scale = 1.0 + np.abs(y).max()
    n = len(y)
    pj = (np.tril(lu, -1) + np.eye(n)) @ np.triu(lu)  # the rows of J, swapped as factored
    jac = pj.copy()
    for k in reversed(range(n)):
        jac[[k, piv[k]]] = jac[[piv[k], k]]
    wrong = lu_factor_small(0.5 * jac)
    for factors in ((lu, piv), wrong):
        y2, u2, a2, it2, _, _ = _spinning_step(fmb12, factors)
        assert it2 > 0
        assert np.abs(y2 - y).max() < 1e-13 * scale
        assert np.abs(u2 - u).max() < 1e-13 * scale * 10.0  # u = u* + c1 Δy, c1 = 20 / s
