"""The full reference the MPC tracks: 13-states and motor commands for a reference of ink positions.

:func:`consistent` repairs a reference whose velocities do not match its positions;
:func:`reference_states` builds the states by differential flatness (attitude along the required
thrust, body rates from consecutive attitudes, the body shifted so the stylus tip draws the path);
:func:`reference_inputs` inverts the dynamics for the motor commands; :func:`padded_at_rest`
extends the states past the end for the receding horizon.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from magnasketch.filters import moving_average
from magnasketch.model import params as P
from magnasketch.model.attitude import quat_conj, quat_mul, thrust_attitude, to_body
from magnasketch.model.dynamics import contact_batch, rotor_drag_equal
from magnasketch.reference import Reference


def consistent(ref: Reference, rtol: float = 0.2) -> tuple[Reference, str | None]:
    """``ref`` itself if its velocities match its positions, else a copy whose velocity and
    acceleration are differentiated from the positions (the paper's waypoint files carry velocities
    10x smaller than their positions imply), with a note saying so."""
    v_pos = np.gradient(ref.pos, ref.dt, axis=0)
    scale = max(float(np.abs(v_pos).max()), 1e-6)
    if float(np.abs(ref.vel - v_pos).max()) <= rtol * scale:
        return ref, None
    acc = moving_average(np.gradient(v_pos, ref.dt, axis=0), 7)
    note = (
        "reference velocities do not match its positions (max "
        f"{np.abs(ref.vel).max():.3g} m/s written, {scale:.3g} m/s implied): using velocities "
        "and accelerations differentiated from the positions"
    )
    return replace(ref, vel=v_pos, acc=acc), note


MAX_REFERENCE_TILT_RAD = np.radians(20.0)


def reference_states(ref: Reference, p: np.ndarray, iterations: int = 4) -> np.ndarray:
    """Dynamically consistent full 13-states (T, 13) for a reference of ink positions.

    ``ref.pos`` is where the stylus should draw (for a level drone at rest, the state position
    itself). The attitude points the thrust along m (a + g z) - F_contact - F_drag (differential
    flatness, with the stylus's normal, magnet and friction forces and the rotor drag at that
    state) with the reference yaw; the body rates follow from consecutive attitudes; the centre of
    mass is shifted horizontally so that the tilted, deflected stylus tip (not the body) lands on
    the reference, with the velocity of the shifted path. The attitude keeps the reference's acceleration: differentiating the shift again
    would invert the tip's pendulum coupling (x_tip = x - (L/g) d2x/dt2), singular near sqrt(g/L);
    the neglected term is of order (L/g)^2 d4x/dt4, microns for a drawing. Iterated because the
    contact force depends on the state.
    """
    n = len(ref)
    dt = ref.dt
    X = np.zeros((n, 13))
    X[:, 0:3] = ref.pos
    X[:, 3] = 1.0
    X[:, 7:10] = ref.vel
    acc = ref.acc
    level = np.array([p[P.TIPX], p[P.TIPY]])
    g = np.array([0.0, 0.0, p[P.GRAV]])
    physical = int(p[P.CONTACT]) == 2
    drag = np.zeros((n, 3))
    for _ in range(iterations if physical or p[P.DRAG] else 1):
        # contact forces for the planned tip motion: rates and the shift's velocity would feed back
        # into friction, whose direction is ill-defined at rest
        Xc = X.copy()
        Xc[:, 7:10] = ref.vel
        Xc[:, 10:13] = 0.0
        contact = contact_batch(Xc, p)
        f = p[P.MASS] * (acc + g) - contact[:, 5:8] - drag
        horiz = np.linalg.norm(f[:, 0:2], axis=1)
        cap = np.maximum(f[:, 2], 1e-9) * np.tan(MAX_REFERENCE_TILT_RAD)
        f[:, 0:2] *= np.minimum(1.0, cap / np.maximum(horiz, 1e-12))[:, None]
        q = thrust_attitude(f / p[P.MASS] - g, ref.yaw, p[P.GRAV])
        X[:, 3:7] = q
        if n > 1:
            dq = quat_mul(quat_conj(q[:-1]), q[1:])
            w = 2.0 * dq[:, 1:4] * np.sign(dq[:, 0:1]) / dt
            X[:-1, 10:13] = w
            X[-1, 10:13] = w[-1]
        if physical and n > 2:  # put the tip, not the body, on the path
            Xc[:, 3:7] = q
            tip = contact_batch(Xc, p)[:, 0:2] - X[:, 0:2]
            X[:, 0:2] = ref.pos[:, 0:2] + level - tip
            X[:, 7:9] = np.gradient(X[:, 0:2], dt, axis=0)
        drag = rotor_drag_equal(X[:, 3:7], X[:, 7:10], np.linalg.norm(f, axis=1), p)
    return X


def reference_inputs(xref: np.ndarray, p: np.ndarray, dt: float) -> np.ndarray:
    """Motor commands (T, 4) that produce the reference's acceleration and angular acceleration
    (inverse dynamics through the mixer; contact forces at the reference included)."""
    T = len(xref)
    wdot = np.gradient(xref[:, 10:13], dt, axis=0) if T > 1 else np.zeros((T, 3))
    acc = np.gradient(xref[:, 7:10], dt, axis=0) if T > 1 else np.zeros((T, 3))
    kt, km, arm = p[P.KT], p[P.KM], p[P.ARM]
    mix = np.array(
        [
            [kt, kt, kt, kt],
            [-arm * kt, -arm * kt, arm * kt, arm * kt],
            [-arm * kt, arm * kt, arm * kt, -arm * kt],
            [-km, km, -km, km],
        ]
    )
    J = p[P.JXX : P.JZZ + 1]
    contact = contact_batch(xref, p)
    tip = np.array([p[P.TIPX], p[P.TIPY], p[P.TIPZ]])
    q = xref[:, 3:7]
    zb = np.stack(
        [
            2 * (q[:, 1] * q[:, 3] + q[:, 0] * q[:, 2]),
            2 * (q[:, 2] * q[:, 3] - q[:, 0] * q[:, 1]),
            1 - 2 * (q[:, 1] ** 2 + q[:, 2] ** 2),
        ],
        axis=1,
    )
    f = p[P.MASS] * (acc + np.array([0.0, 0.0, p[P.GRAV]])) - contact[:, 5:8]
    if p[P.DRAG]:
        f = f - rotor_drag_equal(q, xref[:, 7:10], np.linalg.norm(f, axis=1), p)
    w = xref[:, 10:13]
    f_body = to_body(q, contact[:, 5:8])
    tau = J * wdot + np.cross(w, J * w) - np.cross(tip, f_body)
    wrench = np.column_stack([np.sum(f * zb, axis=1), tau])
    return wrench @ np.linalg.inv(mix).T


def padded_at_rest(xref: np.ndarray, rows: int) -> np.ndarray:
    """``xref`` (T, 13) followed by ``rows`` copies of its last state with zero velocity and body
    rates (the drone holding the last position)."""
    xpad = np.vstack([xref, np.repeat(xref[-1:], rows, axis=0)])
    xpad[len(xref) :, 7:13] = 0.0
    return xpad
