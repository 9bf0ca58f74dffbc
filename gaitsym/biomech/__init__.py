"""gaitsym.biomech."""
