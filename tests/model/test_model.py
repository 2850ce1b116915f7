"""Dynamics, contact physics and the linearisation."""

from __future__ import annotations

import numpy as np
import pytest

from magnasketch.config import load_config
from magnasketch.model.dynamics import contact_info, rk4_step, rollout, state_derivative
from magnasketch.model.equilibrium import hover, in_contact
from magnasketch.model.errorstate import compose, difference
from magnasketch.model.linearize import discrete_jacobians, equilibrium_residual
from magnasketch.model.params import DRAG, TIPX, combined_body, pack, without_friction

H = 0.01


def _fd_jacobians(p, x0, u0):
    x1 = rk4_step(x0, u0, p, H)
    A, B, e = np.zeros((12, 12)), np.zeros((12, 4)), 1e-6
    for j in range(12):
        d = np.zeros(12)
        d[j] = e
        A[:, j] = (
            difference(rk4_step(compose(x0, d), u0, p, H), x1)
            - difference(rk4_step(compose(x0, -d), u0, p, H), x1)
        ) / (2 * e)
    for j in range(4):
        du = np.zeros(4)
        du[j] = e
        B[:, j] = (
            difference(rk4_step(x0, u0 + du, p, H), x1)
            - difference(rk4_step(x0, u0 - du, p, H), x1)
        ) / (2 * e)
    return A, B


@pytest.mark.parametrize("name", ["cf21", "paper", "cf21-free"])
@pytest.mark.parametrize("where", ["hover", "contact", "moving"])
def test_jacobians_match_finite_differences(name: str, where: str) -> None:
    m = load_config(name).model
    p = pack(m)
    x, u = hover(m, z=0.3) if where == "hover" else in_contact(m, 0.002)
    if where == "moving":  # tilted, sliding and rotating in contact
        x = compose(
            x, np.array([0.001, -0.002, 0, 0.05, -0.03, 0.1, 0.1, -0.05, 0.01, 0.2, 0.1, -0.3])
        )
        u = u + np.array([0.01, -0.02, 0.0, 0.015])
    if name == "paper" and where != "moving":
        p = without_friction(p)  # its friction has a kink at v = 0: no derivative to compare
    A, B = discrete_jacobians(p, x, u, H)
    Af, Bf = _fd_jacobians(p, x, u)
    assert np.allclose(A, Af, atol=1e-6 * max(1, np.abs(A).max()))
    assert np.allclose(B, Bf, atol=1e-6 * max(1, np.abs(B).max()))


@pytest.mark.parametrize("name", ["cf21", "cf21-free", "paper"])
def test_equilibria_hold(name: str) -> None:
    m = load_config(name).model
    p = pack(m)
    for x, u in [hover(m, 0.5), in_contact(m, 0.002)]:
        assert equilibrium_residual(p, x, u, H) < 1e-8
    x, u = hover(load_config("paper").model)
    assert u[0] == pytest.approx(
        (0.033885 * 9.8 + 2.0) / (4 * 0.1471), rel=1e-3
    )  # 3.96: impossible


def test_payload_is_combined_with_airframe() -> None:
    m = load_config().model
    mt, com, j = combined_body(m)
    assert mt == pytest.approx(m.airframe_mass_kg + m.payload_mass_kg)
    assert com[2] == pytest.approx(m.payload_mass_kg * m.payload_com_m[2] / mt)
    # a payload hanging below adds to roll/pitch inertia far more than to yaw
    assert j[0] - m.airframe_inertia_kgm2[0] > 10 * (j[2] - m.airframe_inertia_kgm2[2])


def test_contact_normal_force_never_negative_and_lifts_off() -> None:
    m = load_config().model
    p = pack(m)
    x, _ = hover(m, 0.0)
    normals, gaps, fz = [], [], []
    for z in np.linspace(-0.015, 0.03, 400):
        x[2] = z
        c = contact_info(x, p)
        normals.append(c[3])
        gaps.append(c[4])
        fz.append(c[7])
    normals, gaps, fz = map(np.array, (normals, gaps, fz))
    assert normals.min() >= 0
    assert normals[0] > normals[len(normals) // 4] > 0  # pressing harder pushes back harder
    assert gaps[-1] > 0.02 and normals[-1] == 0  # lifted 3 cm: off the board, no normal force
    assert abs(fz[-1]) < 0.01 * m.magnet_pull_N  # magnet pull fades with the gap
    # preload 2 mm: the arm pushes the drone up by kv * 2 mm
    x[2] = -0.002
    assert contact_info(x, p)[7] == pytest.approx(m.arm_k_vertical_Npm * 0.002)
    # deeper than the arm's travel the end stop takes over (much stiffer)
    x[2] = -m.arm_travel_vertical_m - 0.001
    assert contact_info(x, p)[7] > m.arm_k_vertical_Npm * (m.arm_travel_vertical_m + 0.001) + 1.0


def test_friction_opposes_sliding_and_scales_with_normal_force() -> None:
    m = load_config().model
    p = pack(m)
    x, _ = in_contact(m, 0.002)
    x[7] = 0.1
    c = contact_info(x, p)
    assert c[5] < 0 and abs(c[6]) < 1e-12
    assert -c[5] == pytest.approx(m.friction_mu * c[3], rel=0.01)  # saturated Coulomb at 0.1 m/s
    assert c[0] < x[0] + pack(m)[TIPX]  # the compliant arm lets the tip lag behind
    x[7] = 0.0
    assert abs(contact_info(x, p)[5]) < 1e-12  # smoothed: no force at rest


def test_free_fall_and_hover_rollout() -> None:
    m = load_config("cf21-free").model
    p = pack(m)
    x, u = hover(m, 1.0)
    X = rollout(x, np.zeros((100, 4)), p, H)
    assert X[-1, 2] == pytest.approx(1.0 - 0.5 * 9.8 * 1.0**2, abs=1e-6)
    X = rollout(x, np.tile(u, (100, 1)), p, H)
    assert np.abs(X[-1] - x).max() < 1e-9
    # a roll torque command rolls the drone about +x
    du = np.array([-0.01, -0.01, 0.01, 0.01])
    assert state_derivative(x, u + du, p)[10] > 0


def test_rotor_drag_brakes_horizontal_motion_only() -> None:
    """Foerster's rotor drag: -k_d * (sum of rotor speeds) * v in the rotor plane, ~8 mN per m/s at
    hover; a vertical climb is not braked, and with k_d = 0 nothing is."""
    m = load_config("cf21-free").model
    p = pack(m)
    x, u = hover(m, 1.0)
    x[7], x[8], x[9] = 0.1, -0.05, 0.2
    a = state_derivative(x, u, p)[7:10]
    omega = np.sqrt(m.kt_N * u / m.rotor_thrust_coef_N_s2).sum()
    expect = -m.rotor_drag_kg_per_rad * omega * np.array([0.1, -0.05]) / m.mass_kg
    assert a[:2] == pytest.approx(expect, rel=1e-9)
    assert 0.006 < -expect[0] * m.mass_kg / 0.1 < 0.010  # N per m/s
    assert abs(a[2]) < 1e-9
    p0 = pack(load_config("paper").model)  # the paper's model has none
    assert p0[DRAG] == 0.0
    # tilted and yawed: the drag is in the rotor plane, R diag(1, 1, 0) R' v
    half = np.radians([10.0, 0.0, 30.0]) / 2  # roll 10 deg, then yaw 30 deg about world z
    qr = np.array([np.cos(half[0]), np.sin(half[0]), 0.0, 0.0])
    qy = np.array([np.cos(half[2]), 0.0, 0.0, np.sin(half[2])])
    w, x_, y_, z_ = qy
    q = np.array([w * qr[0] - x_ * qr[1], w * qr[1] + x_ * qr[0], y_ * qr[0] + z_ * qr[1],
                  z_ * qr[0] - y_ * qr[1]])  # fmt: skip
    x[3:7] = q
    still = x.copy()
    still[7:10] = 0.0
    a_drag = state_derivative(x, u, p)[7:10] - state_derivative(still, u, p)[7:10]
    qw, qx, qy_, qz = q
    R = np.array([[1 - 2 * (qy_**2 + qz**2), 2 * (qx * qy_ - qw * qz), 2 * (qx * qz + qw * qy_)],
                  [2 * (qx * qy_ + qw * qz), 1 - 2 * (qx**2 + qz**2), 2 * (qy_ * qz - qw * qx)],
                  [2 * (qx * qz - qw * qy_), 2 * (qy_ * qz + qw * qx), 1 - 2 * (qx**2 + qy_**2)]])  # fmt: skip
    expect = -m.rotor_drag_kg_per_rad * omega * (R @ np.diag([1.0, 1.0, 0.0]) @ R.T @ x[7:10])
    assert a_drag == pytest.approx(expect / m.mass_kg, rel=1e-9, abs=1e-15)
    assert abs(np.dot(R[:, 2], a_drag)) < 1e-12  # nothing along the thrust axis
