"""Closed-form constrained-motion steady state (4.37)-(4.51), docs/theory.md §4.5."""

import numpy as np
import pytest

from impedance_pbd import InputError
from impedance_pbd.control._steady_state import (
    apparent_stiffness,
    steady_state_directional,
    steady_state_isotropic,
)


def random_case(rng):
    n = rng.normal(size=3)
    n /= np.linalg.norm(n)
    return dict(
        x_ref=rng.normal(scale=0.3, size=3), x_E=rng.normal(scale=0.3, size=3), normal=n,
        k_E=10 ** rng.uniform(2, 6), delta=rng.normal(scale=2.0, size=3),
    )


def balance_residual(x_eq, x_ref, x_E, n, k_E, K_x, delta):
    """(4.38): delta = k_E n n^T (x_E - x_eq) - K_x (x_eq - x_ref); returns lhs - rhs."""
    nn = np.outer(n, n)
    return delta - (k_E * nn @ (x_E - x_eq) - K_x @ (x_eq - x_ref))


def test_isotropic_satisfies_the_force_balance():
    # thesis (4.37)/(4.38) with K_x = k_x I; (4.40) and (4.42) separately
    rng = np.random.default_rng(41)
    for _ in range(50):
        c = random_case(rng)
        k_x = 10 ** rng.uniform(1, 4)
        x_eq, f_eq = steady_state_isotropic(c["x_ref"], c["x_E"], c["normal"], c["k_E"], k_x,
                                            c["delta"])
        n, nn = c["normal"], np.outer(c["normal"], c["normal"])
        scale = c["k_E"] * 1.0 + k_x
        res = balance_residual(x_eq, c["x_ref"], c["x_E"], n, c["k_E"], k_x * np.eye(3),
                               c["delta"])
        np.testing.assert_allclose(res, 0.0, atol=1e-12 * scale)
        bracket = (c["k_E"] * c["x_E"] - c["k_E"] * x_eq - k_x * x_eq + k_x * c["x_ref"]
                   - c["delta"])
        np.testing.assert_allclose(nn @ bracket, 0.0, atol=1e-12 * scale)  # (4.40)
        np.testing.assert_allclose((np.eye(3) - nn) @ (k_x * c["x_ref"] - k_x * x_eq - c["delta"]),
                                   0.0, atol=1e-12 * scale)  # (4.42)
        # (4.45) follows from (4.44) and (4.39): f = k_E n n^T (x_eq - x_E)
        np.testing.assert_allclose(f_eq, c["k_E"] * nn @ (x_eq - c["x_E"]), rtol=1e-9,
                                   atol=1e-12 * scale)


def test_directional_satisfies_the_force_balance_and_a_linear_solve():
    # thesis (4.46), (4.48) with K_x = k_f n n^T + k_p (I - n n^T); oracle: solve (4.38) for x_eq
    rng = np.random.default_rng(42)
    for _ in range(50):
        c = random_case(rng)
        k_f, k_p = 10 ** rng.uniform(1, 3), 10 ** rng.uniform(2, 4)
        n, nn = c["normal"], np.outer(c["normal"], c["normal"])
        K_x = k_f * nn + k_p * (np.eye(3) - nn)
        x_eq, f_eq = steady_state_directional(c["x_ref"], c["x_E"], n, c["k_E"], k_f, k_p,
                                              c["delta"])
        # (k_E nn^T + K_x) x_eq = k_E nn^T x_E + K_x x_ref - delta
        oracle = np.linalg.solve(c["k_E"] * nn + K_x, c["k_E"] * nn @ c["x_E"]
                                 + K_x @ c["x_ref"] - c["delta"])
        np.testing.assert_allclose(x_eq, oracle, rtol=0, atol=1e-11)
        scale = c["k_E"] + k_p
        res = balance_residual(x_eq, c["x_ref"], c["x_E"], n, c["k_E"], K_x, c["delta"])
        np.testing.assert_allclose(res, 0.0, atol=1e-12 * scale)
        np.testing.assert_allclose(
            nn @ (c["k_E"] * c["x_E"] - c["k_E"] * x_eq - k_f * x_eq + k_f * c["x_ref"]
                  - c["delta"]), 0.0, atol=1e-12 * scale)  # (4.46)
        np.testing.assert_allclose((np.eye(3) - nn) @ (-k_p * (x_eq - c["x_ref"]) - c["delta"]),
                                   0.0, atol=1e-12 * scale)  # (4.48)
        # (4.51) from (4.50) and (4.39)
        np.testing.assert_allclose(f_eq, c["k_E"] * nn @ (x_eq - c["x_E"]), rtol=1e-9,
                                   atol=1e-12 * scale)


def test_printed_4_47_violates_the_normal_balance():
    # docs/theory.md §4.5, §8.17: the extracted (4.47) has k_E/(k_E+k_f) * delta_eq as its
    # last term; solving (4.46) directly gives k_E/(k_E+k_f) * x_E.  The printed form breaks (4.46).
    rng = np.random.default_rng(43)
    c = random_case(rng)
    k_f, k_p, k_E = 100.0, 2000.0, c["k_E"]
    n, nn = c["normal"], np.outer(c["normal"], c["normal"])
    x_ref, x_E, delta = c["x_ref"], c["x_E"], c["delta"]

    def residual_4_46(x_eq):
        return nn @ (k_E * x_E - k_E * x_eq - k_f * x_eq + k_f * x_ref - delta)

    x_n_printed = nn @ (k_f / (k_E + k_f) * (x_ref - delta / k_f) + k_E / (k_E + k_f) * delta)
    x_eq, _ = steady_state_directional(x_ref, x_E, n, k_E, k_f, k_p, delta)
    assert np.linalg.norm(residual_4_46(x_eq)) < 1e-9
    assert np.linalg.norm(residual_4_46(x_n_printed + (np.eye(3) - nn) @ x_eq)) > 1.0


def test_thesis_example_ten_newton():
    # docs/theory.md §4.5: k_f = 100 N/m, setpoint 0.1 m through the surface, k_E = 1e5 N/m
    # -> 9.99001 N
    n = np.array([0.0, 1.0, 0.0])  # simulation surface normal along Y0 (docs/theory.md §1.3)
    x_E = np.array([0.3, 0.4, 0.1])
    x_ref = x_E - 0.1 * n
    x_eq, f_eq = steady_state_directional(x_ref, x_E, n, 1e5, 100.0, 2000.0)
    assert np.linalg.norm(f_eq) == pytest.approx(9.99001, abs=5e-6)
    np.testing.assert_allclose(f_eq / np.linalg.norm(f_eq), -n)  # pushes into the surface
    np.testing.assert_allclose(x_eq[[0, 2]], x_ref[[0, 2]])  # tangential position held
    assert x_E[1] - x_eq[1] == pytest.approx(9.99001 / 1e5, rel=1e-5)  # penetration f/k_E
    assert apparent_stiffness(1e5, 100.0) * 0.1 == pytest.approx(9.99001, abs=5e-6)


def test_isotropic_is_directional_with_equal_gains_and_normal_sign_is_irrelevant():
    rng = np.random.default_rng(44)
    c = random_case(rng)
    a = steady_state_isotropic(c["x_ref"], c["x_E"], c["normal"], c["k_E"], 300.0, c["delta"])
    b = steady_state_directional(c["x_ref"], c["x_E"], c["normal"], c["k_E"], 300.0, 300.0,
                                 c["delta"])
    np.testing.assert_array_equal(a[0], b[0])
    np.testing.assert_array_equal(a[1], b[1])
    flipped = steady_state_isotropic(c["x_ref"], c["x_E"], -3.0 * c["normal"], c["k_E"], 300.0,
                                     c["delta"])
    np.testing.assert_allclose(flipped[0], a[0], atol=1e-15)
    np.testing.assert_allclose(flipped[1], a[1], atol=1e-10)


def test_limits_of_the_apparent_stiffness():
    # docs/theory.md §4.5: ~ k_x if k_E >> k_x, ~ k_E if k_x >> k_E
    assert apparent_stiffness(1e9, 100.0) == pytest.approx(100.0, rel=1e-6)
    assert apparent_stiffness(100.0, 1e9) == pytest.approx(100.0, rel=1e-6)
    assert apparent_stiffness(np.inf, 250.0) == 250.0
    np.testing.assert_allclose(apparent_stiffness([1e5, 2e5], 100.0),
                               [1e7 / 100100.0, 2e7 / 200100.0], rtol=1e-15)
    with pytest.raises(InputError, match="k_E"):
        apparent_stiffness(0.0, 1.0)


def test_rigid_surface_and_vectorisation():
    rng = np.random.default_rng(45)
    cases = [random_case(rng) for _ in range(6)]
    stack = {key: np.array([c[key] for c in cases]) for key in cases[0]}
    x_eq, f_eq = steady_state_directional(stack["x_ref"], stack["x_E"], stack["normal"],
                                          stack["k_E"], 120.0, 900.0, stack["delta"])
    assert x_eq.shape == f_eq.shape == (6, 3)
    for i, c in enumerate(cases):
        xi, fi = steady_state_directional(c["x_ref"], c["x_E"], c["normal"], c["k_E"], 120.0,
                                          900.0, c["delta"])
        np.testing.assert_allclose(x_eq[i], xi, rtol=1e-15, atol=1e-16)
        np.testing.assert_allclose(f_eq[i], fi, rtol=1e-15, atol=1e-16)
    # k_E = inf: the tip sits on the surface, the force is k_f n n^T (x_ref - delta/k_f - x_E)
    c = cases[0]
    n, nn = c["normal"], np.outer(c["normal"], c["normal"])
    x_r, f_r = steady_state_directional(c["x_ref"], c["x_E"], n, np.inf, 120.0, 900.0, c["delta"])
    np.testing.assert_allclose(nn @ x_r, nn @ c["x_E"], atol=1e-15)
    np.testing.assert_allclose(f_r, 120.0 * nn @ (c["x_ref"] - c["delta"] / 120.0 - c["x_E"]),
                               rtol=1e-12, atol=1e-13)
    with pytest.raises(InputError, match="normal"):
        steady_state_isotropic(c["x_ref"], c["x_E"], [0.0, 0.0, 0.0], 1e4, 100.0)
    with pytest.raises(InputError, match="k_x"):
        steady_state_isotropic(c["x_ref"], c["x_E"], n, 1e4, np.inf)
    with pytest.raises(InputError, match="x_ref"):
        steady_state_isotropic(c["x_ref"][:2], c["x_E"], n, 1e4, 100.0)
