"""Small float-tuple vector helpers for the autopilots' inner loops (numpy per call would cost
more than the whole control law at the control rate of every carrier)."""

from __future__ import annotations

import math


def dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def cross3(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def add(a, b, s=1.0):
    return (a[0] + s * b[0], a[1] + s * b[1], a[2] + s * b[2])


def scale(a, s):
    return (a[0] * s, a[1] * s, a[2] * s)


def norm(a):
    return math.sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2])


def unit(a, fallback=(1.0, 0.0, 0.0)):
    n = norm(a)
    return scale(a, 1.0 / n) if n > 1e-9 else fallback


def clip(x, lo, hi):
    return lo if x < lo else hi if x > hi else x


def mul_t(R, v):
    return (R[0][0] * v[0] + R[1][0] * v[1] + R[2][0] * v[2],
            R[0][1] * v[0] + R[1][1] * v[1] + R[2][1] * v[2],
            R[0][2] * v[0] + R[1][2] * v[1] + R[2][2] * v[2])
