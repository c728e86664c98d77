"""The moment edge detector's systematic offset, characterised once: the
Type B input of every measurement's ``edge_offset`` term
(:mod:`experiments.measure.budget`).

The offset is the mean signed distance (px, > 0 outward) of the detector's
edge points from the exact rim images, per arc of the aperture (front rim,
back rim), measured on renders with exact truth that are never the frames
a result is reported for (``bench/bench_measure_coverage.py --offset``:
:func:`experiments.section_vb.offset.hole_arc_offsets` over their holes,
the true camera). What a measurement carries is ``u_B = sqrt(b^2 + u(b)^2)``
per arc (GUM, JCGM 100:2008, F.2.4.5: a known bias left uncorrected).
"""

from __future__ import annotations

from ..section_vb import EdgeOffset

#: The moment detector's offset on the rendered plates of the coverage bench
#: (see the module docstring; the numbers and their run are in
#: ``bench/results/bench_measure_coverage.json``, key ``"edge_offset"``).
MOMENT_EDGE_OFFSET = EdgeOffset(offset_px=(-0.004, 0.02), u_offset_px=(0.002, 0.01), n_holes=0,
                                tilts_deg=())

#: The default Type B edge offset per detector.
EDGE_OFFSETS = {"moment": MOMENT_EDGE_OFFSET}

__all__ = ["MOMENT_EDGE_OFFSET", "EDGE_OFFSETS"]
