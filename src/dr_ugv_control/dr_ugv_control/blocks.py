"""Stateful discrete-time LTI blocks and the paper's PID discretization.

A :class:`DiscreteBlock` is the run-time form of a SISO python-control system at one sampling
period: it keeps the state x(k) and advances it one sample per :meth:`DiscreteBlock.step`.
The same object runs in the offline simulator, in the ROS nodes and in the tests.
"""
from __future__ import annotations

import control as ct
import numpy as np

__all__ = ['DiscreteBlock', 'pid_discrete', 'zoh', 'as_tf']


def as_tf(sys: ct.LTI) -> ct.TransferFunction:
    """The SISO transfer function of ``sys`` with a monic denominator (den[0] = 1)."""
    tf = ct.tf(sys)
    num = np.atleast_1d(np.squeeze(tf.num[0][0])).astype(float)
    den = np.atleast_1d(np.squeeze(tf.den[0][0])).astype(float)
    return ct.tf(num / den[0], den / den[0], tf.dt)


def zoh(sys: ct.LTI, period: float) -> ct.TransferFunction:
    """Exact zero-order-hold discretization of a continuous SISO system at ``period`` (s)."""
    return as_tf(ct.sample_system(ct.ss(sys), period, method='zoh'))


def pid_discrete(Kp: float, Ti: float, Td: float, T: float) -> ct.TransferFunction:
    """The paper's discrete PID [49]: (q0 + q1 z^-1 + q2 z^-2) / (1 - z^-1) at period T.

    q0 = Kp(1 + Td/T), q1 = -Kp(1 + 2 Td/T - T/Ti), q2 = Kp Td/T. With Kp = 6, Ti = 0.12,
    Td = 0, T = 0.1 it gives eq. 13, (6z - 1)/(z - 1). ``Ti = inf`` removes the integral action.
    """
    q0 = Kp * (1 + Td / T)
    q1 = -Kp * (1 + 2 * Td / T - T / Ti)
    q2 = Kp * Td / T
    if Td == 0:
        return ct.tf([q0, q1], [1, -1], T)
    return ct.tf([q0, q1, q2], [1, -1, 0], T)


class DiscreteBlock:
    """A SISO discrete LTI system with state, stepped once per sample.

    x(k+1) = A x(k) + B u(k),  y(k) = C x(k) + D u(k).
    """

    def __init__(self, sys: ct.LTI):
        if not ct.isdtime(sys, strict=True):
            raise ValueError('DiscreteBlock needs a discrete-time system (dt > 0)')
        if sys.ninputs != 1 or sys.noutputs != 1:
            raise ValueError('DiscreteBlock is SISO')
        ss = ct.ss(sys)
        self.dt = float(ss.dt)
        self.A = np.asarray(ss.A, dtype=float)
        self.B = np.asarray(ss.B, dtype=float).reshape(-1)
        self.C = np.asarray(ss.C, dtype=float).reshape(-1)
        self.D = float(np.asarray(ss.D).reshape(-1)[0])
        self.x = np.zeros(self.A.shape[0])

    @property
    def strictly_proper(self) -> bool:
        return self.D == 0.0

    def free_output(self) -> float:
        """C x(k): the output at sample k that does not depend on u(k) (all of it when D = 0)."""
        return float(self.C @ self.x)

    def step(self, u: float) -> float:
        """Return y(k) for input u(k) and advance the state to x(k+1)."""
        y = float(self.C @ self.x) + self.D * u
        self.x = self.A @ self.x + self.B * u
        return y

    def reset(self, x: np.ndarray | None = None) -> None:
        """Set the state to ``x`` (zero by default)."""
        self.x = np.zeros(self.A.shape[0]) if x is None else np.array(x, dtype=float).reshape(-1)
