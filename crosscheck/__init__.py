"""crosscheck: multibody cross-check of a planar parachute-projectile system."""

__version__ = "0.1.0"
