"""Kinetic theory: moment equations, exact master equation, analytic limits."""
