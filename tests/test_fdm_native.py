"""JSBSim's compiled channel (`cosim.plants.fdm_native`): it finds the C++ objects only where its checks pass,
and a JSBSim fleet flown through it is bit for bit the fleet flown through the Python bindings."""

import ctypes
import dataclasses

import jsbsim
import numpy as np
import pytest

from cosim import fleet, fleet_jsbsim
from cosim.config import FlightConfig
from cosim.environment.gust import CosineGust
from cosim.errors import SimulationError
from cosim.plants import fdm_native
from cosim.plants.fdm import JSBSimFDM

pytestmark = pytest.mark.skipif(not fdm_native.available(), reason="JSBSim's compiled channel is not in use here")

FLIGHT = FlightConfig(duration_s=0.6, gust=CosineGust(start_s=0.2, length_m=2.0), manoeuvre="paper",
                      airspeed_filter_rps=0.0)


def test_the_addresses_are_the_wrapped_objects_and_anything_else_is_refused():
    fdm = JSBSimFDM("osprey")
    wrappers = fdm.native_wrappers()
    found = fdm_native.addresses(wrappers)
    assert found is not None and len(found) == len(wrappers) == 37
    # one address per object: 1 instance, 7 written nodes, 23 read (the flight state's six among them)
    by_object = {id(w): a for w, a in zip(wrappers, found)}
    assert len(set(found)) == len(by_object) == 31
    # not a wrapper, a wrapper of another class, and a node wrapper whose pointer is bent off its object
    assert fdm_native.addresses([object()]) is None
    assert fdm_native.addresses([fdm.jsbsim.get_property_manager()]) is None
    bent = jsbsim.FGPropertyManager().get_node("bent/value", True)
    pointer = ctypes.c_uint64.from_address(id(bent) + 24)
    true_address = pointer.value
    try:
        pointer.value = true_address + 8
        assert fdm_native._layout.address(bent) is None
    finally:
        pointer.value = true_address
    assert fdm_native._layout.address(bent) == true_address


def test_an_unmapped_address_reads_as_none_instead_of_crashing():
    assert fdm_native._read_word(8) is None
    assert fdm_native._read_word(id(FLIGHT)) is not None  # a live object's first word: its reference count


def _flights() -> list[FlightConfig]:
    """Four flights: a gust that passes, one in turbulence, one calm, one with a longer gust."""
    return [dataclasses.replace(FLIGHT, seed=1), dataclasses.replace(FLIGHT, seed=2, turbulence="light"),
            dataclasses.replace(FLIGHT, seed=3, gust=None),
            dataclasses.replace(FLIGHT, seed=4, gust=CosineGust(start_s=0.1, length_m=10.0))]


@pytest.mark.slow
@pytest.mark.parametrize("traces", [(), (0, 1, 2, 3)], ids=["blocks", "tick-by-tick"])
def test_a_fleet_through_the_channel_is_the_fleet_through_the_bindings(monkeypatch, traces):
    through_channel = fleet.fly_fleet(_flights(), traces=traces)
    monkeypatch.setattr(fdm_native, "addresses", lambda wrappers: None)
    through_bindings = fleet.fly_fleet(_flights(), traces=traces)
    for a, b in zip(through_channel.flights, through_bindings.flights):
        assert a.outcome == b.outcome
        timeless = {"wall_s": 0, "realtime_factor": 0}
        assert {**a.summary, **timeless} == {**b.summary, **timeless}
        for name in a.recording.channels if a.recording else ():
            np.testing.assert_array_equal(a.recording[name], b.recording[name], err_msg=name)


@pytest.mark.slow
@pytest.mark.parametrize("traces", [(), (0,)], ids=["blocks", "tick-by-tick"])
@pytest.mark.parametrize("native", [True, False], ids=["channel", "bindings"])
def test_a_jsbsim_that_stops_stops_the_fleet_with_an_error(monkeypatch, traces, native):
    build = fleet_jsbsim.build_plant

    def stopping(config, model):  # the second flight's JSBSim ends its run (`Run()` returns false)
        plant = build(config, model)
        if config.seed == 2:
            plant.fdm.jsbsim["simulation/terminate"] = 1
        return plant

    monkeypatch.setattr(fleet_jsbsim, "build_plant", stopping)
    if not native:
        monkeypatch.setattr(fdm_native, "addresses", lambda wrappers: None)
    with pytest.raises(SimulationError, match="JSBSim stopped"):
        fleet.fly_fleet(_flights()[:2], traces=traces)
