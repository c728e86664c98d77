"""The moment edge detector's systematic offset, characterised once: the
Type B input of every measurement's ``edge_offset`` term
(:mod:`experiments.measure.budget`).

The offset is the mean signed distance (px, > 0 outward) of the detector's
edge points from the exact rim images, per arc of the aperture (front rim,
back rim), measured on renders with exact truth that are never the frames
a result is reported for (``bench/bench_measure_coverage.py --offset``:
:func:`experiments.section_vb.offset.hole_arc_offsets` over 90 holes of
three frames per plate at 15-33 degrees, the true camera, 320 x 240 px,
fx = 950 px, 64 spp, the ccd_1990 sensor). A thin plate's rim and a thick
plate's differ (on the 6 mm plate the lit wall beside the rims pulls both
arcs inward by ~0.03 px), so each has its own. What a measurement carries
is ``u_B = sqrt(b^2 + u(b)^2)`` per arc (GUM, JCGM 100:2008, F.2.4.5: a
known bias left uncorrected). Another set-up (optics, sensor, scale)
should characterise its own and pass it (``edge_offset=``).
"""

from __future__ import annotations

from ..section_vb import EdgeOffset

#: The moment detector on a thin plate (front rim only: both entries are its).
MOMENT_THIN = EdgeOffset(offset_px=(-0.00497, -0.00497), u_offset_px=(0.00099, 0.00099), n_holes=90,
                         tilts_deg=(15.1, 33.1, 20.0))
#: The moment detector on the 6 mm plate (front arc, back arc).
MOMENT_THICK = EdgeOffset(offset_px=(-0.0338, -0.0305), u_offset_px=(0.0027, 0.0028), n_holes=90,
                          tilts_deg=(15.1, 33.1, 20.0))
#: The characterised offsets: detector -> (thin plate, thick plate).
EDGE_OFFSETS = {"moment": (MOMENT_THIN, MOMENT_THICK)}


def default_edge_offset(detector: str, thickness_mm: float) -> EdgeOffset | None:
    """The characterised offset of ``detector`` for a plate ``thickness_mm``
    thick; None where it has none."""
    pair = EDGE_OFFSETS.get(detector)
    return None if pair is None else pair[1 if thickness_mm > 0 else 0]


__all__ = ["MOMENT_THIN", "MOMENT_THICK", "EDGE_OFFSETS", "default_edge_offset"]
