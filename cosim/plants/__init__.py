"""The plants the bridge flies: the paper's linear Osprey (`paper`) and the JSBSim stand-in (`jsbsim_plant`,
over the unit adapter `fdm`), behind the `Plant` protocol of `base`."""
