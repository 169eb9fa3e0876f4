"""Panel views (the only layer that imports Panel)."""
