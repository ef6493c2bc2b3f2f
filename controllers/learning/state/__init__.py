"""Checkpoints of every trainer (atomic, sha256-checked, no pickle) and each trainer's
state as JSON values and arrays, restored bit for bit on resume."""
