"""worlds/sim."""
