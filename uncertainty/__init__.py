"""uncertainty: see README.md."""
