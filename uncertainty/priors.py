"""The explicit priors of :func:`uncertainty.posterior`.

All are proper (bounded support, normalisable):

* normal: uniform on the unit sphere (isotropic), restricted to the cap of
  half-angle ``max_tilt_deg`` around the closed-form cone's axis (pointing
  back at the camera) and to the side of the camera (``n . c < 0``). In the
  sampled angles (phi1, phi2) with ``n ~ tan(phi1) m + tan(phi2) w + d0``
  (gnomonic coordinates on the cone frame) this density is
  ``(1 + t1^2 + t2^2)^(-3/2) (1 + t1^2) (1 + t2^2)``, ``t_k = tan(phi_k)``.
  Each mode is restricted to its branch's half, ``sign(phi1) = branch sign``
  (the mirror plane of the two closed-form solutions);
* centre: uniform in volume, depth ``z`` in ``depth_mm`` and direction
  within ``max_off_axis_deg`` of the optical axis;
* sigma (when sampled): uniform in ``log sigma`` on ``sigma_px`` (Jeffreys'
  scale prior, truncated);
* radius (only with two views and an unknown radius): uniform on ``radius_mm``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._errors import UncertaintyInputError


@dataclass(frozen=True)
class PosePrior:
    """Support and shape of the priors (see module docstring)."""

    max_tilt_deg: float = 85.0
    depth_mm: tuple[float, float] = (1.0, 1.0e5)
    max_off_axis_deg: float = 80.0
    sigma_px: tuple[float, float] = (1.0e-4, 1.0e2)
    radius_mm: tuple[float, float] = (1.0e-3, 1.0e5)

    def __post_init__(self) -> None:
        ok = (0 < self.max_tilt_deg < 90 and 0 < self.depth_mm[0] < self.depth_mm[1]
              and 0 < self.max_off_axis_deg < 90 and 0 < self.sigma_px[0] < self.sigma_px[1]
              and 0 < self.radius_mm[0] < self.radius_mm[1])
        if not ok:
            raise UncertaintyInputError(f"invalid prior: {self}")

    @property
    def tan2_tilt(self) -> float:
        return float(np.tan(np.deg2rad(self.max_tilt_deg)) ** 2)

    @property
    def tan2_off_axis(self) -> float:
        return float(np.tan(np.deg2rad(self.max_off_axis_deg)) ** 2)
