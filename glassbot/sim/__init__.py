"""The simulation: a world with glass physics, the robot, and protocol-level emulators of both devices."""
