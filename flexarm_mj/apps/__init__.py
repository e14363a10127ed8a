"""Command-line applications: ``flexarm`` and ``flexarm reproduce``."""
