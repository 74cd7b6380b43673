"""The quadrotor plant: rotor mixer, rotation, inertia and Coriolis matrices, equations of motion.

Paper equations (1), (2), (6), (9), (10), (12) and (26); docs/algorithm.md sections 3 and 4.
``W(eta)`` (Euler rates to body rates) converts between the body moment ``M_b`` of rotors and
geometric controllers and the generalized torque ``tau = W^T M_b`` that eq. (26) takes.
The Coriolis matrix, which the paper leaves to its reference [27], is the Raffo/Luukkonen form
written out in ``paper-notes.md``.

State (docs/algorithm.md section 1)::

    s = [x, y, z, phi, theta, psi, xd, yd, zd, phid, thetad, psid]

with ``xi = [x, y, z]`` (m) and ``eta = [phi, theta, psi]`` (rad, ZYX Euler angles). The control
is the thrust ``T`` (N) and the generalized torque ``tau`` (N m) of the Euler-angle coordinates.

Scalars are handled with :mod:`math` (clearer and faster than tiny numpy arrays); the matrices
returned by the public functions are numpy arrays.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from ..model.params import QuadParams

__all__ = [
    "STATE_SIZE",
    "rotation_matrix",
    "thrust_direction",
    "body_rate_matrix",
    "body_moment_to_tau",
    "tau_to_body_moment",
    "mass_matrix",
    "coriolis_matrix",
    "uncertainty",
    "state_derivative",
    "mixer",
    "inverse_mixer",
]

STATE_SIZE = 12
"""Length of the state vector ``[xi, eta, xi_d, eta_d]``."""


def rotation_matrix(eta: Sequence[float]) -> np.ndarray:
    """Rotation ``R_BE`` from the body frame to the earth frame, eq. (2) (ZYX Euler angles)."""
    phi, theta, psi = (float(v) for v in eta)
    sph, cph = math.sin(phi), math.cos(phi)
    sth, cth = math.sin(theta), math.cos(theta)
    sps, cps = math.sin(psi), math.cos(psi)
    return np.array(
        [
            [cps * cth, cps * sth * sph - sps * cph, cps * sth * cph + sps * sph],
            [sps * cth, sps * sth * sph + cps * cph, sps * sth * cph - cps * sph],
            [-sth, cth * sph, cth * cph],
        ]
    )


def thrust_direction(eta: Sequence[float]) -> np.ndarray:
    """Third column ``R_BE e3`` of eq. (2): the earth-frame direction of the thrust (algorithm.md 3.1)."""
    phi, theta, psi = (float(v) for v in eta)
    return np.array(_thrust_direction(phi, theta, psi))


def _thrust_direction(phi: float, theta: float, psi: float) -> tuple[float, float, float]:
    sph, cph = math.sin(phi), math.cos(phi)
    sth, cth = math.sin(theta), math.cos(theta)
    sps, cps = math.sin(psi), math.cos(psi)
    return (cps * sth * cph + sps * sph, sps * sth * cph - cps * sph, cth * cph)


def body_rate_matrix(eta: Sequence[float]) -> np.ndarray:
    """``W(eta)``, with ``omega_b = W eta_d``: the body rates of the Euler rates (the inverse of eq. 3's ``W_BE``).

    ``M(eta) = W^T I W`` (eq. 10).
    """
    phi, theta = float(eta[0]), float(eta[1])
    sph, cph = math.sin(phi), math.cos(phi)
    sth, cth = math.sin(theta), math.cos(theta)
    return np.array([[1.0, 0.0, -sth], [0.0, cph, sph * cth], [0.0, -sph, cph * cth]])


def body_moment_to_tau(eta: Sequence[float], m_b: Sequence[float]) -> np.ndarray:
    """The generalized torque ``tau = W(eta)^T M_b`` (what eq. 26 takes) of the body moment ``M_b``."""
    return body_rate_matrix(eta).T @ np.asarray(m_b, dtype=float)


def tau_to_body_moment(eta: Sequence[float], tau: Sequence[float]) -> np.ndarray:
    """The body moment ``M_b = W(eta)^-T tau`` of the generalized torque ``tau`` (a 3x3 solve)."""
    return np.linalg.solve(body_rate_matrix(eta).T, np.asarray(tau, dtype=float))


def _mass_rows(phi: float, theta: float, p: QuadParams) -> list[list[float]]:
    """The entries of ``M(eta)``, eq. (10), as nested lists."""
    ixx, iyy, izz = p.ixx, p.iyy, p.izz
    sph, cph = math.sin(phi), math.cos(phi)
    sth, cth = math.sin(theta), math.cos(theta)
    m13 = -ixx * sth
    m22 = iyy * cph**2 + izz * sph**2
    m23 = (iyy - izz) * cph * sph * cth
    m33 = ixx * sth**2 + iyy * sph**2 * cth**2 + izz * cph**2 * cth**2
    return [[ixx, 0.0, m13], [0.0, m22, m23], [m13, m23, m33]]


def _coriolis_rows(
    phi: float, theta: float, phid: float, thetad: float, psid: float, p: QuadParams
) -> list[list[float]]:
    """The entries of ``C(eta, eta_d)`` exactly as written in paper-notes.md (Raffo/Luukkonen form)."""
    ixx, iyy, izz = p.ixx, p.iyy, p.izz
    sph, cph = math.sin(phi), math.cos(phi)
    sth, cth = math.sin(theta), math.cos(theta)
    c11 = 0.0
    c12 = (
        (iyy - izz) * (thetad * cph * sph + psid * sph**2 * cth) + (izz - iyy) * psid * cph**2 * cth - ixx * psid * cth
    )
    c13 = (izz - iyy) * psid * cph * sph * cth**2
    c21 = (
        (izz - iyy) * (thetad * cph * sph + psid * sph**2 * cth) + (iyy - izz) * psid * cph**2 * cth + ixx * psid * cth
    )
    c22 = (izz - iyy) * phid * cph * sph
    c23 = -ixx * psid * sth * cth + iyy * psid * sph**2 * sth * cth + izz * psid * cph**2 * sth * cth
    c31 = (iyy - izz) * psid * cth**2 * sph * cph - ixx * thetad * cth
    c32 = (
        (izz - iyy) * (thetad * cph * sph * sth + phid * sph**2 * cth)
        + (iyy - izz) * phid * cph**2 * cth
        + ixx * psid * sth * cth
        - iyy * psid * sph**2 * sth * cth
        - izz * psid * cph**2 * sth * cth
    )
    c33 = (
        (iyy - izz) * phid * cph * sph * cth**2
        - iyy * thetad * sph**2 * cth * sth
        - izz * thetad * cph**2 * cth * sth
        + ixx * thetad * cth * sth
    )
    return [[c11, c12, c13], [c21, c22, c23], [c31, c32, c33]]


def mass_matrix(eta: Sequence[float], params: QuadParams) -> np.ndarray:
    """Inertia matrix ``M(eta) = W^T I W`` of the Euler-angle coordinates, eq. (10) (``W`` of :func:`body_rate_matrix`).

    Symmetric positive definite, ``det M = ixx iyy izz cos^2(theta)`` (algorithm.md section 3).
    """
    return np.array(_mass_rows(float(eta[0]), float(eta[1]), params))


def coriolis_matrix(eta: Sequence[float], eta_d: Sequence[float], params: QuadParams) -> np.ndarray:
    """Coriolis/centripetal matrix ``C(eta, eta_d)`` of eq. (9), the form of paper-notes.md."""
    return np.array(
        _coriolis_rows(float(eta[0]), float(eta[1]), float(eta_d[0]), float(eta_d[1]), float(eta_d[2]), params)
    )


def uncertainty(t: float, state: Sequence[float]) -> np.ndarray:
    """Model uncertainty of Example 4.1, ``Delta_i = xi_i + xi_d_i + sin(t)`` (m/s^2), eq. (12).

    paper-notes.md reads the paper's "Lambda = xi + xi_d + sin(t)" as this acceleration,
    component-wise; algorithm.md 3.2 evaluates it at every RK4 stage.
    """
    return np.array(_uncertainty(t, [float(v) for v in state]))


def _uncertainty(t: float, s: Sequence[float]) -> tuple[float, float, float]:
    st = math.sin(t)
    return (s[0] + s[6] + st, s[1] + s[7] + st, s[2] + s[8] + st)


def state_derivative(
    t: float,
    state: Sequence[float],
    thrust: float,
    tau: Sequence[float],
    params: QuadParams,
    force: Sequence[float] = (0.0, 0.0, 0.0),
    torque: Sequence[float] = (0.0, 0.0, 0.0),
    uncertainty: bool = False,
) -> np.ndarray:
    """Right-hand side ``s_dot = [xi_d, eta_d, xi_dd, eta_dd]`` of the plant (algorithm.md section 3).

    - Translation, eqs. (6) and (12) read with consistent units (paper-notes.md):
      ``xi_dd = (T/m) R e3 - g e3 - Delta - D_xi / m`` with the disturbance force ``force = D_xi``
      (N) and, if ``uncertainty`` is true, ``Delta`` of :func:`uncertainty` at time ``t``.
    - Rotation, eq. (26): ``M(eta) eta_dd + C(eta, eta_d) eta_d + D_eta = tau`` with the
      disturbance torque ``torque = D_eta`` (N m), solved for ``eta_dd`` as a 3x3 linear system.
    """
    s = state.tolist() if isinstance(state, np.ndarray) else [float(v) for v in state]
    p = params
    phi, theta, psi = s[3], s[4], s[5]
    phid, thetad, psid = s[9], s[10], s[11]

    # Translation (eqs. 6, 12).
    rx, ry, rz = _thrust_direction(phi, theta, psi)
    t_over_m = thrust / p.m
    if uncertainty:
        dx, dy, dz = _uncertainty(t, s)
    else:
        dx = dy = dz = 0.0
    xdd = t_over_m * rx - dx - force[0] / p.m
    ydd = t_over_m * ry - dy - force[1] / p.m
    zdd = t_over_m * rz - p.g - dz - force[2] / p.m

    # Rotation (eq. 26): eta_dd = M^-1 (tau - C eta_d - D_eta).
    m_rows = _mass_rows(phi, theta, p)
    c = _coriolis_rows(phi, theta, phid, thetad, psid, p)
    rhs = [tau[i] - (c[i][0] * phid + c[i][1] * thetad + c[i][2] * psid) - torque[i] for i in range(3)]
    eta_dd = np.linalg.solve(np.array(m_rows), np.array(rhs))

    return np.array([s[6], s[7], s[8], phid, thetad, psid, xdd, ydd, zdd, eta_dd[0], eta_dd[1], eta_dd[2]])


def mixer(omega_sq: Sequence[float], params: QuadParams) -> np.ndarray:
    """Rotor model, eq. (1): squared rotor speeds ``Omega_i^2`` -> ``[T, tau1, tau2, tau3]``."""
    w1, w2, w3, w4 = (float(v) for v in omega_sq)
    b, d, kappa = params.b, params.d, params.kappa
    return np.array(
        [
            b * (w1 + w2 + w3 + w4),
            d * b * (w1 - w3),
            d * b * (w2 - w4),
            kappa * (w1 + w3 - w2 - w4),
        ]
    )


def inverse_mixer(control: Sequence[float], params: QuadParams) -> np.ndarray:
    """Inverse of eq. (1) in closed form (algorithm.md section 4): ``[T, tau]`` -> ``Omega_i^2``.

    The squared speeds may come out negative when the command is not realizable by the rotors.
    """
    thrust, tau1, tau2, tau3 = (float(v) for v in control)
    b, d, kappa = params.b, params.d, params.kappa
    common = thrust / (4.0 * b)
    roll = tau1 / (2.0 * d * b)
    pitch = tau2 / (2.0 * d * b)
    yaw = tau3 / (4.0 * kappa)
    return np.array([common + roll + yaw, common + pitch - yaw, common - roll + yaw, common - pitch - yaw])
