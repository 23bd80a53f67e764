"""Validation layer: sweeps, comparison, regime map, report."""
