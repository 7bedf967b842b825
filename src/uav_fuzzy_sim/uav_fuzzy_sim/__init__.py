"""Simulation, scenarios and fast-time runner."""
