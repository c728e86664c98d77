"""experiments: see README.md."""
