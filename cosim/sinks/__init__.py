"""Observers that send each tick of the loop elsewhere: a rerun viewer or file, a MAVLink ground station.
They see the loop through `cosim.observer` and never touch the physics or the control law."""
