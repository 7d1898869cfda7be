"""Simulation: trajectories and sensor error models for samples, tests and benchmarks."""
