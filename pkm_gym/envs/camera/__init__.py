"""The task camera's options: its pose, the random camera of ``random_camera=True``,
per-episode jitter, and the camera a task uses."""
