"""Co-simulation of the RISE-adaptive controller: plants, bridge, disturbances, sinks and the CLI."""
