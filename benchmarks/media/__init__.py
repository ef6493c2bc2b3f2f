"""What a person watches: the quick-start demo episode (video and plot) and one episode
of any controller as a video."""
