"""What the setter knows of the ball: the camera and the sensor protocol, the ballistic fit, the
impacts it finds and the restitution it learns."""
