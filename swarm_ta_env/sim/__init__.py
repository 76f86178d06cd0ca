"""The dynamics: state arrays, compiled kernels, the engine that drives them."""
