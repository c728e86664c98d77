"""The paper's thick-plate geometry for the two-rim tests (experiments.synthetic.thick_plate)."""

from experiments.synthetic.thick_plate import K, RADIUS_MM, THICKNESS_MM, center_error_mm, hole, normal_error_deg

__all__ = ["K", "RADIUS_MM", "THICKNESS_MM", "center_error_mm", "hole", "normal_error_deg"]
