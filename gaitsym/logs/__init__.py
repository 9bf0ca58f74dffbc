"""gaitsym.logs."""
