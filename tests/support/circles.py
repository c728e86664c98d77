"""The solver's property tests' random circles and cameras (experiments.synthetic)."""

from experiments.synthetic import best_branch_errors, random_circles, random_intrinsics
from experiments.synthetic import unit_vectors as unit

__all__ = ["best_branch_errors", "random_circles", "random_intrinsics", "unit"]
