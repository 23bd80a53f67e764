"""DSMC engine (Direct Simulation Monte Carlo with molecular chaos)."""
