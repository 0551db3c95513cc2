"""What is computed from a flight or a model after the fact: metrics, plots, the linearisation comparison."""
