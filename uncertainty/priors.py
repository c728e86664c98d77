"""The explicit priors of :func:`uncertainty.posterior`.

All are proper (bounded support, normalisable):

* normal (``normal``), restricted to the cap of half-angle ``max_tilt_deg``
  around the closed-form cone's axis (pointing back at the camera) and to the
  side of the camera (``n . c < 0``):

  - ``"uniform_tilt"`` (default): uniform in the tilt ``t`` (the angle between
    the normal and the line of sight back to the camera, ``-c / |c|``) and in
    its azimuth, i.e. a density ``1 / sin t`` per unit solid angle
    (proper: its mass is ``2 pi t_max``);
  - ``"isotropic"``: uniform on the unit sphere, density per unit tilt
    ``sin t``.

  Why uniform in tilt by default: near face-on the tilt enters the conic only
  quadratically (the paper's small-angle discussion), the likelihood is flat
  there to second order, and the prior shapes the intervals. The isotropic
  prior says that face-on views are rare (P(t < 5 deg) = 0.4 %), while
  circular targets are set up near face-on on purpose; a credible interval is
  calibrated over the population its prior describes (simulation-based
  calibration, Talts et al. 2018), and over tilts drawn uniformly in 1-5 deg
  the isotropic prior's intervals of the depth cover 93 % against 95 % with
  the uniform-tilt prior (importance sampling of 400 trials,
  bench/bench_uncertainty.py; :mod:`uncertainty.merge`). Far from face-on
  the likelihood dominates and the two agree. In the sampled angles (phi1,
  phi2) with ``n ~ tan(phi1) m + tan(phi2) w + d0`` (gnomonic coordinates on
  the cone frame) the isotropic density is
  ``(1 + t1^2 + t2^2)^(-3/2) (1 + t1^2) (1 + t2^2)``, ``t_k = tan(phi_k)``;
  the uniform-tilt one is that divided by ``sin t``. Both are invariant under
  the reflection that swaps the two closed-form branches, so each branch's
  half, ``sign(phi1) = branch sign`` (the mirror plane of the two solutions),
  holds half the posterior;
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

#: The priors on the normal (module docstring).
NORMAL_PRIORS = ("uniform_tilt", "isotropic")


@dataclass(frozen=True)
class PosePrior:
    """Support and shape of the priors (see module docstring)."""

    max_tilt_deg: float = 85.0
    normal: str = "uniform_tilt"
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
        if self.normal not in NORMAL_PRIORS:
            raise UncertaintyInputError(f"prior normal must be one of {NORMAL_PRIORS}, got {self.normal!r}")

    @property
    def tan2_tilt(self) -> float:
        return float(np.tan(np.deg2rad(self.max_tilt_deg)) ** 2)

    @property
    def tan2_off_axis(self) -> float:
        return float(np.tan(np.deg2rad(self.max_off_axis_deg)) ** 2)
