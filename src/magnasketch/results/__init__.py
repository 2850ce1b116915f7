"""Metrics, plots, 3D replay and the report."""
