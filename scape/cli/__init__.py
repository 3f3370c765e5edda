"""Command-line entry points of SCAPE."""
