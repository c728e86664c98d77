"""pytest plugin of circlepose (registered through the ``pytest11`` entry point)."""
