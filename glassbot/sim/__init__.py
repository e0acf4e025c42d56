"""The simulation: a world with glass physics, the robot, and protocol-level emulators of both devices."""

from glassbot.sim.world import World, WorldError

__all__ = ["World", "WorldError"]
