"""Model assembly: plain NumPy/SciPy arrays for the track, the vehicle and the contact."""
