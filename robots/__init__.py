"""Robot models built for the demos: the dual-arm Panda with its paddle."""

from .dual_panda import DualPanda, converge_home, load_dual_panda

__all__ = ["DualPanda", "converge_home", "load_dual_panda"]
