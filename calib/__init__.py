"""calib: see README.md."""
