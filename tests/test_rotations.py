"""Property tests of the finite-rotation kernels (flexgym.rotations).

References: the closed-form identities of finite rotations (Géradin & Cardona 2001, ch. 4):
R(Ψ) orthogonal with det 1, R(Ψ)Ψ = Ψ, Rᵀ dR = (T dΨ)~, R T = Tᵀ, quaternion/CRV/Euler
round trips.
Tolerances are round-off level (1e-12 or tighter relative), or finite-difference truncation where
a finite difference is the reference.
"""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from flexgym import rotations as rot

vec = st.lists(st.floats(-3.0, 3.0), min_size=3, max_size=3).map(np.array)
small_vec = st.lists(st.floats(-1e-6, 1e-6), min_size=3, max_size=3).map(np.array)
euler = st.tuples(st.floats(-3.1, 3.1), st.floats(-1.5, 1.5), st.floats(-3.1, 3.1)).map(np.array)


@given(vec)
def test_rotation_matrix_is_orthogonal_and_fixes_axis(psi):
    r = rot.rotation_matrix(psi)
    assert np.allclose(r.T @ r, np.eye(3), atol=1e-13)
    assert np.isclose(np.linalg.det(r), 1.0, atol=1e-13)
    assert np.allclose(r @ psi, psi, atol=1e-13)


@given(vec)
def test_crv_round_trip(psi):
    # the representative returned has |Ψ| <= π; compare rotations, and vectors when |Ψ| < π
    back = rot.rotation_to_crv(rot.rotation_matrix(psi))
    assert np.allclose(rot.rotation_matrix(back), rot.rotation_matrix(psi), atol=1e-12)
    if np.linalg.norm(psi) < np.pi - 1e-6:
        assert np.allclose(back, psi, atol=1e-10)


def test_near_pi_rotation_round_trip():
    # Shepperd's method stays accurate at φ -> π where the trace-based formula fails
    axis = np.array([1.0, 2.0, -0.5]) / np.linalg.norm([1.0, 2.0, -0.5])
    for phi in (np.pi - 1e-9, np.pi, np.pi - 1e-4):
        r = rot.rotation_matrix(phi * axis)
        back = rot.rotation_to_crv(r)
        assert np.allclose(rot.rotation_matrix(back), r, atol=1e-12)


@given(vec)
def test_tangent_operator_identities(psi):
    r = rot.rotation_matrix(psi)
    t = rot.tangent_operator(psi)
    assert np.allclose(r @ t, t.T, atol=1e-12)
    # Rᵀ dR = (T dΨ)~ checked with a central difference along a random direction
    d = np.array([0.3, -0.7, 0.2])
    h = 1e-6
    dr = (rot.rotation_matrix(psi + h * d) - rot.rotation_matrix(psi - h * d)) / (2 * h)
    assert np.allclose(r.T @ dr, rot.skew(t @ d), atol=1e-8)


@given(vec, vec)
def test_tangent_operator_derivative_by_complex_step(psi, v):
    h = 1e-30
    a1 = rot.tangent_operator_derivative(psi, v)
    for j in range(3):
        p = psi.astype(complex)
        p[j] += 1j * h
        col = (rot.tangent_operator(p) @ v.astype(complex)).imag / h
        assert np.allclose(a1[:, j], col, rtol=1e-12, atol=1e-12)


@given(small_vec)
def test_small_angle_limits(psi):
    # series branch: R ≈ I + Ψ̃, T ≈ I − Ψ̃/2 (errors O(φ²))
    assert np.allclose(rot.rotation_matrix(psi), np.eye(3) + rot.skew(psi), atol=1e-12)
    assert np.allclose(rot.tangent_operator(psi), np.eye(3) - 0.5 * rot.skew(psi), atol=1e-12)


def test_series_and_closed_form_agree_at_switch():
    # continuity of the coefficients across the series threshold φ² = 1
    lo = np.array(rot.rotation_coefficients(1.0 - 1e-12))
    hi = np.array(rot.rotation_coefficients(1.0 + 1e-12))
    assert np.allclose(lo, hi, rtol=1e-11)


def test_zero_rotation_complex_step_is_finite():
    p = np.zeros(3, dtype=complex)
    p[0] = 1e-30j
    assert np.all(np.isfinite(rot.tangent_operator(p)))
    assert np.all(np.isfinite(rot.crv_to_quaternion(p)))


@given(vec)
def test_quaternion_matches_crv(psi):
    q = rot.crv_to_quaternion(psi)
    assert np.isclose(np.linalg.norm(q), 1.0, atol=1e-13)
    assert np.allclose(rot.quaternion_to_rotation(q), rot.rotation_matrix(psi), atol=1e-12)


@given(euler)
def test_euler_round_trip(e):
    r = rot.euler_to_rotation(e)
    assert np.allclose(r.T @ r, np.eye(3), atol=1e-13)
    assert np.allclose(rot.euler_to_rotation(rot.rotation_to_euler(r)), r, atol=1e-10)
    q = rot.euler_to_quaternion(e)
    assert np.allclose(rot.quaternion_to_rotation(q), r, atol=1e-12)


def test_euler_elementary_rotations():
    # pure roll φ: right wing (y) goes down (+z in a z-down G frame)
    r = rot.euler_to_rotation(np.array([0.3, 0.0, 0.0]))
    assert np.isclose((r @ np.array([0.0, 1.0, 0.0]))[2], np.sin(0.3))
    # pure pitch θ: nose (x) goes up (−z)
    r = rot.euler_to_rotation(np.array([0.0, 0.2, 0.0]))
    assert np.isclose((r @ np.array([1.0, 0.0, 0.0]))[2], -np.sin(0.2))


@settings(max_examples=25)
@given(vec)
def test_quaternion_propagation_constant_rate(omega):
    # ζ̇ = ½ ζ ⊗ (0, ω) with constant body rate has the exact solution ζ(t) = ζ0 ⊗ exp(½ ω t)
    q0 = rot.crv_to_quaternion(np.array([0.1, -0.2, 0.3]))
    q = q0.copy()
    n, t = 2000, 1.0
    dt = t / n
    for _ in range(n):  # RK4 on the rate equation
        k1 = rot.quaternion_rate(q, omega)
        k2 = rot.quaternion_rate(q + 0.5 * dt * k1, omega)
        k3 = rot.quaternion_rate(q + 0.5 * dt * k2, omega)
        k4 = rot.quaternion_rate(q + dt * k3, omega)
        q = q + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    exact = rot.quaternion_step(q0, omega, t)
    assert np.allclose(q, exact, atol=1e-9)


@given(vec)
def test_rescale_and_branch(psi):
    big = psi / max(np.linalg.norm(psi), 1e-3) * 5.0  # |Ψ| = 5 > π
    small = rot.crv_rescale(big)
    assert np.linalg.norm(small) <= np.pi + 1e-12
    assert np.allclose(rot.rotation_matrix(small), rot.rotation_matrix(big), atol=1e-12)
    back = rot.crv_closest_branch(small, big)
    assert np.allclose(back, big, atol=1e-12)
