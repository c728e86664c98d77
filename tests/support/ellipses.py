"""Exact ellipse points shared by the ellipse-fitting tests."""

from __future__ import annotations

import numpy as np

#: A circle seen at a 48 degree tilt: semi-axes 30 x 20 px, major axis at 0.6 rad.
GENERIC = (412.3, 287.6, 30.0, 20.0, 0.6)
#: Very eccentric (a / b = 20) and rotated past 90 degrees.
ECCENTRIC = (150.0, 420.0, 200.0, 10.0, 2.2)


def ellipse_points(e, n: int, arc_deg: float = 360.0, start: float = 0.3) -> np.ndarray:
    """``n`` exact points equally spaced in the parametric angle over ``arc_deg``."""
    cu, cv, a, b, th = e
    t = start + np.linspace(0.0, np.radians(arc_deg), n, endpoint=arc_deg < 360)
    c, s = np.cos(th), np.sin(th)
    x, y = a * np.cos(t), b * np.sin(t)
    return np.column_stack([cu + c * x - s * y, cv + s * x + c * y])


def param_error_px(e_hat, e_true) -> float:
    """Largest displacement (px) between two ellipses' parameters (theta scaled by a)."""
    d = np.abs(np.subtract(e_hat[:4], e_true[:4]))
    dth = abs((e_hat[4] - e_true[4] + np.pi / 2) % np.pi - np.pi / 2)
    return float(max(d.max(), dth * e_true[2]))
