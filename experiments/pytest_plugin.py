"""pytest plugin of circlepose (registered through the ``pytest11`` entry point).

Fixtures hand a test a rendered frame with its exact truth, rendered once
per set-up and cached on disk by content hash (:mod:`experiments.frame_cache`):

- ``render_frame``: a factory ``render_frame(tilt_deg=15, noise=True,
  distortion=0.0, spp=16, seed=0, sphere=False) -> render.Frame``;
- ``rendered_plate`` / ``rendered_sphere``: one frame each, parametrised
  indirectly, e.g.
  ``@pytest.mark.parametrize("rendered_plate", [{"tilt_deg": 30, "noise": False}], indirect=True)``.

Assertion helpers (:mod:`experiments.assertions`) are re-exported:
``from experiments.pytest_plugin import assert_pose_close``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Callable

import pytest

from .assertions import PoseDeviation, assert_pose_close, pose_deviation

__all__ = ["assert_pose_close", "pose_deviation", "PoseDeviation", "frame_cache_root", "render_frame",
           "rendered_plate", "rendered_sphere"]


def _cache_dir(config: pytest.Config) -> Path | None:
    cache = getattr(config, "cache", None)
    return cache.mkdir("circlepose") if cache is not None else None


@pytest.fixture(scope="session")
def frame_cache_root(pytestconfig: pytest.Config) -> Path | None:
    """The folder of cached rendered frames for ``experiments.frame_cache.cached_render``'s
    ``root``: pytest's cache folder, or None (the default cache) when pytest
    runs without its cache provider."""
    return _cache_dir(pytestconfig)


@pytest.fixture(scope="session")
def render_frame(pytestconfig: pytest.Config) -> Callable[..., Any]:
    """Factory of cached rendered frames (see the module docstring)."""
    # lazy: pytest loads this plugin in every run; Mitsuba loads only when a test asks for a frame
    from .frame_cache import cached_render, plate_scene, sphere_scene

    root = _cache_dir(pytestconfig)

    def make(tilt_deg: float = 15.0, noise: bool | str = True, distortion: float | tuple = 0.0, spp: int = 16,
             seed: int = 0, sphere: bool = False, **scene_kw: Any) -> Any:
        build = sphere_scene if sphere else plate_scene
        return cached_render(build(tilt_deg, noise, distortion, **scene_kw), spp=spp, seed=seed, root=root)

    return make


def _params(request: pytest.FixtureRequest) -> dict[str, Any]:
    return dict(getattr(request, "param", None) or {})


@pytest.fixture
def rendered_plate(request: pytest.FixtureRequest, render_frame: Callable[..., Any]) -> Any:
    """A rendered back-lit plate (``render.Frame``: image, radiance, truth);
    indirect parameters: ``tilt_deg``, ``noise``, ``distortion``, ``spp``, ``seed``."""
    return render_frame(**_params(request))


@pytest.fixture
def rendered_sphere(request: pytest.FixtureRequest, render_frame: Callable[..., Any]) -> Any:
    """A rendered sphere in front of the plate; same parameters as ``rendered_plate``."""
    return render_frame(sphere=True, **_params(request))
