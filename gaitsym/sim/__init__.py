"""gaitsym.sim."""
