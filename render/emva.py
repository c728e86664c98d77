"""The EMVA 1288 linear camera model: irradiance -> digital numbers.

Functional model (EMVA Standard 1288, Release 4.0 Linear, Sections 2-3), per
pixel, with ``L`` the rendered linear radiance (arbitrary units)::

    mu_p    = photons_per_radiance * L                  mean photons per exposure
    mu_e    = eta * mu_p * (1 + prnu_ij)                 quantum efficiency, PRNU
    n_e     ~ Poisson(mu_e), clipped at saturation_capacity_e
    n_d     = n_e + dsnu_ij + N(0, sigma_d^2)            DSNU and temporal dark noise
    y       = round(K * n_d + black_level_dn), clipped to [0, 2^bits - 1]

so that the photon-transfer relation of EMVA 1288 eq. (6) holds:
``sigma_y^2 = K^2 sigma_d^2 + sigma_q^2 + K (mu_y - mu_y.dark)`` with
``sigma_q^2 = 1/12 DN^2``. The fixed patterns (``dsnu_ij``, ``prnu_ij``) are
drawn from ``fixed_pattern_seed`` (a property of the camera, identical in
every frame); the temporal noise from the frame's seed.

Frame-grabber effects of an analogue camera (``ccd_1990``) are applied to the
analogue signal before digitisation: a horizontal Gaussian low-pass (the
video bandwidth) and a per-line horizontal jitter (line-sync timing). The
horizontal scale factor between sensor and digitiser pixels that Tsai's
calibration estimates is a geometric property and lives in the camera's
``K`` (the aspect ``fy / fx``), not here.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, replace

import numpy as np
from scipy import ndimage

from ._errors import SceneError, UnknownPresetError


@dataclass(frozen=True)
class SensorModel:
    """Parameters of the EMVA 1288 linear model (see the module docstring).

    Attributes
    ----------
    preset : str
        Name of the preset the parameters came from (``"custom"`` otherwise).
    bits : int
        ADC resolution, 8 to 16.
    quantum_efficiency : float
        eta, photo-electrons per photon, in (0, 1].
    photons_per_radiance : float
        Mean photons collected by one pixel in one exposure per unit of
        rendered radiance (exposure time, f-number and pixel area folded in).
    saturation_capacity_e : float
        Full-well capacity, electrons.
    system_gain_dn_per_e : float
        K, digital numbers per electron.
    dark_noise_e : float
        sigma_d, temporal dark noise, electrons rms.
    dsnu_e : float
        Dark-signal non-uniformity (spatial std of the dark offset), electrons.
    prnu : float
        Photo-response non-uniformity (spatial relative std of the gain).
    black_level_dn : float
        Offset added before quantisation, DN.
    fixed_pattern_seed : int
        Seed of the DSNU/PRNU maps (the camera's "serial number").
    analog_lowpass_px : float
        Sigma (px) of a horizontal Gaussian low-pass of the analogue video
        signal; 0 disables it.
    line_jitter_px : float
        Std (px) of a random horizontal shift of each line; 0 disables it.
    """

    preset: str = "custom"
    bits: int = 12
    quantum_efficiency: float = 0.7
    photons_per_radiance: float = 30000.0
    saturation_capacity_e: float = 32000.0
    system_gain_dn_per_e: float = 0.125
    dark_noise_e: float = 6.6
    dsnu_e: float = 1.0
    prnu: float = 0.005
    black_level_dn: float = 16.0
    fixed_pattern_seed: int = 1288
    analog_lowpass_px: float = 0.0
    line_jitter_px: float = 0.0

    def __post_init__(self) -> None:
        _validate_sensor(self)

    @property
    def max_dn(self) -> int:
        """Largest digital number, ``2^bits - 1``."""
        return (1 << self.bits) - 1

    @property
    def dtype(self) -> type:
        """``numpy.uint8`` for 8-bit sensors, ``numpy.uint16`` otherwise."""
        return np.uint8 if self.bits <= 8 else np.uint16

    def noiseless(self) -> "SensorModel":
        """The same sensor without temporal noise and fixed patterns (for tests)."""
        return replace(self, dark_noise_e=0.0, dsnu_e=0.0, prnu=0.0, line_jitter_px=0.0)

    def to_dict(self) -> dict:
        return asdict(self)


def _validate_sensor(s: SensorModel) -> None:
    def need(ok: bool, name: str, what: str) -> None:
        if not ok:
            raise SceneError(f"must be {what}, got {getattr(s, name)!r}", f"sensor.{name}")

    need(isinstance(s.bits, int) and 8 <= s.bits <= 16, "bits", "an integer from 8 to 16")
    need(0 < s.quantum_efficiency <= 1, "quantum_efficiency", "in (0, 1]")
    for name in ("photons_per_radiance", "saturation_capacity_e", "system_gain_dn_per_e"):
        need(np.isfinite(getattr(s, name)) and getattr(s, name) > 0, name, "finite and > 0")
    for name in ("dark_noise_e", "dsnu_e", "prnu", "black_level_dn", "analog_lowpass_px", "line_jitter_px"):
        need(np.isfinite(getattr(s, name)) and getattr(s, name) >= 0, name, "finite and >= 0")
    need(s.black_level_dn < (1 << s.bits) - 1, "black_level_dn", f"below 2^bits - 1 = {(1 << s.bits) - 1}")


#: ``ccd_1990``: a 2/3-inch interline CCD video camera of the paper's era (JVC
#: TK-870U, 510 x 492 effective pixels) digitised by an 8-bit frame grabber
#: (Matrox PIP-640B, 640 x 480). No EMVA 1288 data exist for it; the values
#: are representative assumptions, stated here so they can be challenged:
#: QE 0.35 (interline CCD without microlenses, late 1980s); full well
#: 40 ke-; the 8-bit range set so that saturation maps to 255 above a 10 DN
#: black level (K = 245 / 40000 DN/e-); temporal noise from a video S/N of
#: about 50 dB of peak signal (245 DN / 10^(50/20) = 0.78 DN, i.e. ~127 e-,
#: rounded to 130 e-); DSNU 0.5 DN; PRNU 1 %. The frame-grabber effects are
#: off by default (the linear EMVA model and its photon-transfer check assume
#: uncorrelated pixels); set ``analog_lowpass_px`` ~0.5 (video bandwidth) and
#: ``line_jitter_px`` ~0.05 (line-sync PLL jitter) to model them.
CCD_1990 = SensorModel(
    preset="ccd_1990",
    bits=8,
    quantum_efficiency=0.35,
    photons_per_radiance=0.75 * 40000.0 / 0.35,
    saturation_capacity_e=40000.0,
    system_gain_dn_per_e=245.0 / 40000.0,
    dark_noise_e=130.0,
    dsnu_e=0.5 / (245.0 / 40000.0),
    prnu=0.01,
    black_level_dn=10.0,
    analog_lowpass_px=0.0,
    line_jitter_px=0.0,
)

#: ``cmos_modern``: a current global-shutter CMOS sensor, the Sony IMX174
#: (5.86 um pixels) as published in vendors' EMVA 1288 data sheets (e.g.
#: Basler acA1920-155um, FLIR Blackfly S BFS-U3-23S3M; values rounded):
#: QE ~0.70 at 525 nm, saturation capacity ~32 ke-, temporal dark noise
#: ~6.6 e-, 12-bit ADC with the gain set so that saturation maps to full
#: scale; DSNU ~1 e-, PRNU ~0.5 %.
CMOS_MODERN = SensorModel(
    preset="cmos_modern",
    bits=12,
    quantum_efficiency=0.70,
    photons_per_radiance=0.75 * 32000.0 / 0.70,
    saturation_capacity_e=32000.0,
    system_gain_dn_per_e=(4095.0 - 16.0) / 32000.0,
    dark_noise_e=6.6,
    dsnu_e=1.0,
    prnu=0.005,
    black_level_dn=16.0,
)

#: The named sensor presets.
SENSOR_PRESETS: dict[str, SensorModel] = {"ccd_1990": CCD_1990, "cmos_modern": CMOS_MODERN}


def sensor_preset(name: str, **overrides) -> SensorModel:
    """The named preset (``"ccd_1990"``, ``"cmos_modern"``), with fields overridden.

    Raises :class:`UnknownPresetError` (field ``sensor.preset``) for other names.
    """
    if name not in SENSOR_PRESETS:
        raise UnknownPresetError(
            f"sensor.preset: unknown sensor preset {name!r}; known: {sorted(SENSOR_PRESETS)}", "sensor.preset"
        )
    unknown = set(overrides) - set(SensorModel.__dataclass_fields__)
    if unknown:
        raise SceneError(f"unknown sensor fields {sorted(unknown)}", "sensor")
    return replace(SENSOR_PRESETS[name], **overrides)


def _fixed_patterns(shape: tuple[int, int], sensor: SensorModel) -> tuple[np.ndarray, np.ndarray]:
    """DSNU offsets (electrons) and PRNU gain deviations, from the camera's seed."""
    rng = np.random.default_rng([sensor.fixed_pattern_seed, 0xF1CED])
    dsnu = rng.standard_normal(shape) * sensor.dsnu_e
    prnu = rng.standard_normal(shape) * sensor.prnu
    return dsnu, prnu


def _line_jitter(signal: np.ndarray, sigma_px: float, rng: np.random.Generator) -> np.ndarray:
    """Shift each image row by its own Gaussian offset (linear interpolation)."""
    shift = rng.standard_normal(signal.shape[0]) * sigma_px
    rows, cols = np.indices(signal.shape, dtype=np.float64)
    return ndimage.map_coordinates(signal, [rows, cols - shift[:, None]], order=1, mode="nearest")


def apply_sensor(irradiance, sensor: SensorModel, seed: int) -> np.ndarray:
    """Digitise a linear radiance image with the EMVA 1288 model.

    Parameters
    ----------
    irradiance : array_like, shape (H, W)
        Linear rendered radiance per pixel (renderer units, >= 0).
    sensor : SensorModel
        The camera (see the module docstring for the equations).
    seed : int
        Seed of the temporal noise (shot noise, dark noise, line jitter).

    Returns
    -------
    ndarray, shape (H, W), uint8 (bits <= 8) or uint16
        Digital numbers.
    """
    L = np.asarray(irradiance, dtype=np.float64)
    if L.ndim != 2 or not np.all(np.isfinite(L)) or np.any(L < 0):
        raise SceneError("irradiance must be a finite, non-negative (H, W) array", "irradiance")
    rng = np.random.default_rng([int(seed), 0xE3FA])
    dsnu, prnu = _fixed_patterns(L.shape, sensor)
    mu_e = sensor.quantum_efficiency * sensor.photons_per_radiance * L * (1.0 + prnu)
    electrons = np.minimum(rng.poisson(np.maximum(mu_e, 0.0)), sensor.saturation_capacity_e).astype(np.float64)
    signal = electrons + dsnu + rng.standard_normal(L.shape) * sensor.dark_noise_e
    if sensor.analog_lowpass_px > 0:
        signal = ndimage.gaussian_filter1d(signal, sensor.analog_lowpass_px, axis=1, mode="nearest")
    if sensor.line_jitter_px > 0:
        signal = _line_jitter(signal, sensor.line_jitter_px, rng)
    dn = np.rint(sensor.system_gain_dn_per_e * signal + sensor.black_level_dn)
    return np.clip(dn, 0, sensor.max_dn).astype(sensor.dtype)
