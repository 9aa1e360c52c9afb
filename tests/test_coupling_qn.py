"""The quasi-Newton update of the aero-structure coupling (IQN-ILS, aeroelastic.interface_qn).

References: for a linear map H(x) = J x + b, IQN-ILS is a Krylov method on (I − J) x = b
(Degroote, Bathe & Vierendeels 2009, Comput. Struct. 87:793): it terminates in at most n + 1
evaluations, where the plain iteration needs log(tol)/log(ρ) (about 220 for ρ(J) = 0.9 and
1e-10), and with the pairs of a previous solve kept it reaches a new right-hand side in 2
evaluations (3 in floating point, see the test). (J is taken symmetric with ‖J‖ < 1: the
accelerator falls back to the plain iteration when a pass increases the residual, which for a
contracting map only stale or noisy pairs can do.) On the HALE (verification, the code against
itself): both coupling updates converge to the same solution, the tightly converged one
(tolerance 1e-8); at the default tolerance the quasi-Newton update needs fewer passes and is
closer to it.
"""

import numpy as np
import pytest

from flexgym.aeroelastic.interface_qn import InterfaceQuasiNewton
from flexgym.scenarios.hale import build_simulation


def _linear_problem(n: int = 30, radius: float = 0.9, seed: int = 0):
    rng = np.random.default_rng(seed)
    q, _ = np.linalg.qr(rng.normal(size=(n, n)))
    eig = radius * np.linspace(-1.0, 1.0, n)
    return (q * eig) @ q.T, rng


def _solve(qn, jac, b, max_passes=100, tol=1e-10):
    """Passes to reach |H(x) − x| <= tol |x*| from x = 0, and the final error."""
    exact = np.linalg.solve(np.eye(len(b)) - jac, b)
    x = np.zeros_like(b)
    qn.start_step()
    passes = 0
    while passes < max_passes:
        passes += 1
        h = jac @ x + b
        if np.linalg.norm(h - x) <= tol * np.linalg.norm(exact):
            qn.observe(x, h)
            break
        x = qn.update(x, h)
    qn.end_step()
    return passes, float(np.linalg.norm(x - exact) / np.linalg.norm(exact))


def test_linear_fixed_point_terminates_in_n_plus_one_passes():
    jac, rng = _linear_problem()
    n = jac.shape[0]
    b = rng.normal(size=n)
    x, passes = np.zeros(n), 0
    exact = np.linalg.solve(np.eye(n) - jac, b)
    while np.linalg.norm(jac @ x + b - x) > 1e-10 * np.linalg.norm(exact):
        x, passes = jac @ x + b, passes + 1
    assert passes > 200  # the plain iteration x <- H(x) contracts by 0.9 per pass
    qn = InterfaceQuasiNewton(reuse=4)
    passes, err = _solve(qn, jac, b)
    assert passes <= n + 2 and err < 1e-8  # finite termination: n + 1 evaluations, + the check
    for _ in range(3):  # new right-hand sides: the kept pairs span R^n, Newton at once
        # (2 passes in exact arithmetic; the nearly dependent Krylov columns leave 1e-9..1e-7
        # in the first update, so one more pass reaches 1e-8: measured 3, and 3-4 for seeds 1-3)
        passes, err = _solve(qn, jac, rng.normal(size=n), tol=1e-8)
        assert passes <= 3 and err < 1e-7


def test_pairs_are_forgotten_without_reuse_and_on_reset():
    jac, rng = _linear_problem()
    n = jac.shape[0]
    for qn, clear in ((InterfaceQuasiNewton(reuse=0), False), (InterfaceQuasiNewton(), True)):
        _solve(qn, jac, rng.normal(size=n))
        if clear:
            assert qn.n_columns >= n - 2  # the first solve took about n + 1 passes
            qn.reset()
        assert qn.n_columns == 0
        passes, _ = _solve(qn, jac, rng.normal(size=n))
        assert passes > n // 2  # learning the Jacobian again


def test_repeated_passes_keep_the_update_finite():
    # identical passes give zero secant columns; the filter drops them and the update stays a
    # plain relaxation step, never a NaN
    qn = InterfaceQuasiNewton()
    x, h = np.zeros(5), np.ones(5)
    for _ in range(4):
        nxt = qn.update(x, h)
        assert np.all(np.isfinite(nxt))
    assert np.allclose(nxt, h)


def test_filter_drops_a_column_one_at_a_time():
    # columns a, a + 1e-8 b, b (newest first, b orthogonal to a): the middle one adds 1e-8 of
    # its norm to span{a} and is dropped; b is then independent of what is kept, and kept
    from flexgym.aeroelastic.interface_qn import _filtered_qr

    a, b = np.eye(4)[0], np.eye(4)[1]
    q, upper, keep = _filtered_qr([a, a + 1e-8 * b, b])
    assert keep == [0, 2]
    assert np.allclose(q @ upper, np.column_stack([a, b]))
    assert np.allclose(q.T @ q, np.eye(2))


@pytest.mark.parametrize(
    "kwargs, word",
    [({"reuse": -1}, "reuse"), ({"reuse": 1.5}, "reuse"), ({"first_relaxation": 0.0},
     "first_relaxation"), ({"first_relaxation": 2.0}, "first_relaxation"),
     ({"max_columns": 0}, "max_columns")],
)  # fmt: skip
def test_bad_settings_are_refused(kwargs, word):
    with pytest.raises(ValueError, match=word):
        InterfaceQuasiNewton(**kwargs)


def test_next_iterate_needs_a_pass():
    with pytest.raises(RuntimeError, match="observe"):
        InterfaceQuasiNewton().next_iterate()


# ---- the HALE ---------------------------------------------------------------------------------
STEPS = 16


@pytest.fixture(scope="module")
def commands():
    rng = np.random.default_rng(3)  # a new aileron/elevator command every step, as an RL agent
    return [
        {"aileron_right": a, "aileron_left": -a + d, "elevator": e}
        for a, d, e in np.deg2rad(rng.uniform(-5.0, 5.0, size=(STEPS, 3)))
    ]


@pytest.fixture(scope="module")
def hale_sim(tmp_path_factory):
    def make(**options):
        cache = tmp_path_factory.getbasetemp() / "qn"
        return build_simulation("modal", n_elements_semispan=8, n_modes=10, cache_dir=cache,
                                **options)  # fmt: skip

    return make


def _fly(sim, commands):
    sim.reset(roll=np.deg2rad(10.0))
    rows = [sim.step(controls=c) for c in commands]
    state = np.array([np.r_[o.euler, o.rates, o.tip_deflection, o.root_bending] for o in rows])
    return state, np.mean([o.iterations for o in rows])


def test_hale_coupling_updates_converge_to_the_same_solution(hale_sim, commands):
    tight, _ = _fly(hale_sim(coupling="fixed-point", coupling_tol=1e-8,
                             max_coupling_iterations=40), commands)  # fmt: skip
    scale = np.abs(tight).max(axis=0)
    results = {}
    for scheme in ("fixed-point", "quasi-newton"):
        state, passes = _fly(hale_sim(coupling=scheme), commands)
        results[scheme] = (float((np.abs(state - tight).max(axis=0) / scale).max()), passes)
    (err_fp, passes_fp), (err_qn, passes_qn) = results["fixed-point"], results["quasi-newton"]
    # the same solution: 1e-3 per step (the coupling tolerance) accumulates over 16 steps;
    # measured 4.2e-3 (fixed point) and 1.6e-3 (quasi-Newton) of each output's scale
    assert err_fp < 1e-2 and err_qn < 1e-2, results
    assert passes_qn <= passes_fp - 0.5, results  # measured: 2.9 against 3.9 on the reference mesh
    assert err_qn < err_fp, results


def test_reset_forgets_the_previous_flight(hale_sim, commands):
    # the secant pairs are state: a reset must start the same flight whatever came before
    fresh, _ = _fly(hale_sim(), commands[:6])
    sim = hale_sim()
    _fly(sim, commands[6:])
    again, _ = _fly(sim, commands[:6])
    assert np.array_equal(again, fresh)


def test_unknown_coupling_is_refused(hale_sim):
    with pytest.raises(ValueError, match="coupling"):
        hale_sim(coupling="newton")
    with pytest.raises(ValueError, match="relaxation"):
        hale_sim(coupling="fixed-point", relaxation=0.0)
    with pytest.raises(ValueError, match="coupling_reuse"):
        hale_sim(coupling_reuse=-1)


def test_a_guess_the_structure_cannot_take_falls_back_to_the_plain_update(hale_sim, commands):
    # a quasi-Newton guess that throws the structure's Newton out (here 10^6 times the forces)
    # must not fail a step the fixed point would take: the pairs are dropped and the pass is
    # redone with the last pass's forces
    sim = hale_sim()
    qn, calls = sim._qn, []
    original = qn.next_iterate

    def poisoned():  # the first update shaped by secant pairs goes wrong
        x = original()
        if qn.used_pairs and not calls:
            calls.append(1)
            return 1e6 * x
        return x

    qn.next_iterate = poisoned
    state, _ = _fly(sim, commands[:4])
    reference, _ = _fly(hale_sim(coupling="fixed-point"), commands[:4])
    assert sim.coupling_fallbacks >= 1 and np.all(np.isfinite(state))
    # the same flight to the coupling tolerance (test above: 1e-2 of each output's scale)
    err = np.abs(state - reference).max(axis=0) / np.abs(reference).max(axis=0)
    assert err.max() < 1e-2, err
