"""Observers that take each tick of the loop elsewhere (rerun viewer or file, ...); see `cosim.observer`."""
