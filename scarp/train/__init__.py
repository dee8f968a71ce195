"""Training SCARP: losses and the training loop behind ``scarp train``."""
