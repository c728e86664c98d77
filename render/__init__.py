"""render: see README.md."""
