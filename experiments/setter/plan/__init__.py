"""What the setter means to do: the impact and the set it aims for, the paddle's reference
splines, and the look-ahead that rehearses them."""
