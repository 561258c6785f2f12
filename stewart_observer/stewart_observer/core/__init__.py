"""ROS-free numerical core (numpy/scipy only)."""

__all__: list[str] = []
