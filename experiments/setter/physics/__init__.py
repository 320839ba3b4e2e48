"""The ball's world: its flight and bounces, the paddle contact, the world an episode drives
(kinematic), and the named throws."""
