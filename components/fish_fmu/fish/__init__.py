"""Pure model of the robotic fish: parameters, servos, multi-body hydrodynamics, swim metrics."""
