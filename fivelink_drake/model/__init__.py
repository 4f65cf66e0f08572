"""The robot: URDF plants, the paper's coordinates, swing dynamics, impact, terrains (no control)."""
