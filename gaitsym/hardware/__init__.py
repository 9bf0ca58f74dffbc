"""gaitsym.hardware."""
