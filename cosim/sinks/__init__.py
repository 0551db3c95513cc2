"""Observers that show a run outside the process: rerun viewer, MAVLink ground station."""
