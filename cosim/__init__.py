"""Co-simulation of the RISE-adaptive controller: plants, the lockstep bridge, the environment, sinks,
analysis, studies and the CLI. `cosim/README.md` maps the rooms."""
