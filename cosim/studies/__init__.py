"""Studies of many flights: the paper's Monte Carlo tables (`paper_tables`)."""
