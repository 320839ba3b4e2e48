"""What an episode leaves: its log and JSON summary, atomic files, figures, the meshcat scene
and the collision distances recomputed from the log."""
