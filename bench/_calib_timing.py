"""The timing mode of ``bench_calib.py``: CPU time of ``calib.calibrate_images``
on one rendered 10-view set per plate, one core, split into detection, edges
(first pass and rim passes) and the bundle, with the profile's top rows.

Importable on its own (``python -c``) so that an older tree of ``calib`` and
``estimate`` put first on the path times the same set (the "before" of a
speed-up); an older ``calibrate_images`` reports no split, only the total.
"""

from __future__ import annotations

import cProfile
import io
import pstats
import time

import calib
import render

from _calib_render_set import rendered_set
from _calib_renders import DRAW_SEED0, EDGE_OPTIONS, SEED, draw_sensor

#: Rows of the profile kept (by cumulative time).
PROFILE_ROWS = 25


def _images(thickness_mm: float, spp: int, sensor: str, keep: list[int] | None = None):
    views = rendered_set(thickness_mm, 10, spp, SEED, "azimuth")
    s = draw_sensor(render.sensor_preset(sensor), 0)
    images = [render.apply_sensor(v.radiance, s, DRAW_SEED0 + i) for i, v in enumerate(views)]
    keep = range(len(views)) if keep is None else keep
    return [views[i] for i in keep], [images[i] for i in keep]


def _calibrate(views, images, thickness_mm):
    return calib.calibrate_images(images, calib.Plate(thickness_mm=thickness_mm), x_axis_px=[v.x_axis_px for v in views],
                                  edge_options=dict(EDGE_OPTIONS, window="matched"))


def profile_rows(prof: cProfile.Profile, n: int = PROFILE_ROWS) -> list[dict]:
    """The top ``n`` functions by cumulative time: calls, own and cumulative seconds."""
    st = pstats.Stats(prof, stream=io.StringIO())
    rows = []
    for (file, line, fn), (cc, nc, tt, ct, _) in st.stats.items():
        rows.append({"function": f"{file.split('/work/')[-1]}:{line}({fn})", "calls": nc, "tottime_s": tt, "cumtime_s": ct})
    rows.sort(key=lambda r: -r["cumtime_s"])
    return rows[:n]


def time_plate(thickness_mm: float, spp: int = 256, sensor: str = "ccd_1990", profile: bool = True,
               keep: list[int] | None = None) -> dict:
    """CPU seconds (one process; BLAS on one thread where the caller set it)
    of one calibration from the plate's 10-view set (or its views ``keep``),
    split where the code reports it, and, with ``profile``, a second run
    under cProfile for its top rows."""
    views, images = _images(thickness_mm, spp, sensor, keep)
    t0 = time.process_time()
    cal = _calibrate(views, images, thickness_mm)
    total = time.process_time() - t0
    out = {"thickness_mm": thickness_mm, "sensor": sensor, "spp": spp, "views": len(images),
           "view_indices": list(range(10)) if keep is None else list(keep), "cpu_s": total,
           "split_cpu_s": cal.info.get("seconds"), "rim_passes": len(cal.info.get("rim_passes", [])) - 1,
           "nfev": cal.info.get("nfev")}
    if profile:
        prof = cProfile.Profile()
        prof.enable()
        _calibrate(views, images, thickness_mm)
        prof.disable()
        out["profile_top"] = profile_rows(prof)
    return out


def time_identifiable(thickness_mm: float, spp: int = 256, sensor: str = "ccd_1990") -> dict:
    """:func:`time_plate` without profile on the views of the 10-view set
    that the code on the path can identify (an older ``identify_grid``
    fails at some steep views): a view it cannot is dropped and the rest
    timed again."""
    keep = list(range(10))
    while True:
        try:
            return time_plate(thickness_mm, spp, sensor, profile=False, keep=keep)
        except calib.UnidentifiedHolesError as exc:
            bad = int(str(exc).split(":")[0].removeprefix("image"))
            keep.remove(keep[bad])


__all__ = ["time_plate", "time_identifiable", "profile_rows"]
