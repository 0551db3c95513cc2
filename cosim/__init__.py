"""Co-simulation of the RISE-adaptive controller: plants, the lockstep bridge, the environment, sinks,
analysis, studies and the CLI. The README's layout section maps the rooms."""
