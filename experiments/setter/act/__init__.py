"""How the setter moves the arms: its priority stack and settings, its joint-velocity commands,
the read-back of the world, and the braking to rest."""
