"""Simulation: the adaptive integrator, the closed-loop simulator, sampled trajectories
and step-response metrics."""
