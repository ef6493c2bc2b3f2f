"""Files written and read safely: atomic writes (never read half-written), JSON read
with limits on size and nesting, and episode videos."""
