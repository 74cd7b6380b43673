"""The worked example of docs/own-controller.md: a cascaded PID controller written in Python."""

import numpy as np


class CascadedPID:
    """Position PID -> thrust and attitude command (eq. 25) -> attitude PID, for any vehicle."""

    def __init__(self, scenario, w_pos=5.0, w_att=100.0, ki=1.0):
        self.p, self.h, self.w, self.ki = scenario.params, scenario.period, (w_pos, w_att), ki
        self.reset()

    def reset(self):
        self.i_pos, self.i_att, self.attitude_reference = np.zeros(3), np.zeros(3), np.zeros(3)

    def pid(self, w, e, e_dot, i):  # critically damped, integral at w / ki-th of w^3
        i += self.ki * w**3 * e * self.h
        return w**2 * e + 2 * w * e_dot + i

    def update(self, t, state, setpoint):
        p, (phi, theta, psi) = self.p, state[3:6]
        a = setpoint[6:9] + self.pid(self.w[0], setpoint[0:3] - state[0:3], setpoint[3:6] - state[6:9], self.i_pos)
        thrust = p.m * (a[2] + p.g) / (np.cos(phi) * np.cos(theta))
        u1, u2 = p.m * a[0] / thrust, p.m * a[1] / thrust
        phi_r = np.arcsin(np.clip(u1 * np.sin(psi) - u2 * np.cos(psi), -1, 1))
        theta_r = np.arcsin(np.clip((u1 * np.cos(psi) + u2 * np.sin(psi)) / np.cos(phi_r), -1, 1))
        self.attitude_reference = np.array([phi_r, theta_r, setpoint[9]])
        rate_r = np.array([0.0, 0.0, setpoint[10]])
        alpha = self.pid(self.w[1], self.attitude_reference - state[3:6], rate_r - state[9:12], self.i_att)
        return np.array([thrust, p.ixx * alpha[0], p.iyy * alpha[1], p.izz * alpha[2]])
