"""Beyond the paper's numerical examples, on rendered images: balls from
their outlines (Section IV) and holes of unknown radius from two views along
the optical axis (Section III-B-2), measured end to end against the truth
and the Cramer-Rao bound.

- :mod:`.setup`: the configuration (:class:`BeyondConfig`: the paper job's
  quick grid; :meth:`BeyondConfig.full`: the benches') and the scenes;
- :mod:`.spheres`, :mod:`.two_views`: one trial (fresh sensor noise on a
  rendered radiance) and one geometry's statistics each;
- :mod:`.job`: :func:`run_beyond` (cached renders, stored trials);
- :mod:`.report`: the tables, the figure and the summary.
"""

from __future__ import annotations

from .job import BeyondResult, run_beyond, run_spheres, run_two_views
from .report import summary_markdown, usable_limit, write_beyond
from .setup import BeyondConfig, ball_scene, scaled_camera, two_view_scenes
from .spheres import centre_bound, opencv_sphere, sphere_cell, sphere_trial
from .two_views import two_view_cell, two_view_trial

__all__ = ["BeyondConfig", "BeyondResult", "run_beyond", "run_spheres", "run_two_views", "write_beyond",
           "summary_markdown", "usable_limit", "ball_scene", "scaled_camera", "two_view_scenes", "sphere_trial",
           "sphere_cell", "centre_bound", "opencv_sphere", "two_view_trial", "two_view_cell"]
