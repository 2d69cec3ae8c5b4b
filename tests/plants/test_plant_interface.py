"""The plant contract (``wl_drake.plants.interface``), checked for every plant the loop can use."""

import dataclasses

import numpy as np
import pytest

from wl_drake.model import VehicleParams, rear_to_front
from wl_drake.plants import (
    PLANT_INPUT_PORTS,
    PLANT_OUTPUT_PORTS,
    HighFidelityParams,
    Plant,
    make_highfidelity_plant,
    make_kinematic_plant,
    make_multibody_plant,
)

pytestmark = pytest.mark.unit

VEHICLE = VehicleParams()
OUTPUT_SIZES = {"state": 4, "front_state": 4, "speed": 1, "true_state": 4, "true_speed": 1}

PLANTS = {
    "kinematic": lambda: make_kinematic_plant(VEHICLE),
    "highfidelity": lambda: make_highfidelity_plant(VEHICLE, payload_until_s=20.0),
    # With the lags off some extra outputs feed through; the contract's outputs still must not.
    "highfidelity_no_lags": lambda: make_highfidelity_plant(
        VEHICLE, dataclasses.replace(HighFidelityParams(), lags=False), payload_until_s=20.0
    ),
    "multibody": lambda: make_multibody_plant(VEHICLE, payload_until_s=20.0),
}
ROUND_TRIP_TOL = {"multibody": 1e-9}
"""The multibody plant reads its pose back through a quaternion and its rest sinks (1e-12 m measured);
the others copy the state into their outputs exactly."""


@pytest.fixture(params=sorted(PLANTS))
def plant(request):
    plant = PLANTS[request.param]()
    plant.test_name = request.param
    return plant


def test_output_sizes_cover_the_contract():
    assert set(OUTPUT_SIZES) == set(PLANT_OUTPUT_PORTS)


def test_ports_and_name(plant):
    assert isinstance(plant, Plant)
    assert plant.get_name() == "plant"
    inputs = [plant.get_input_port(i).get_name() for i in range(plant.num_input_ports())]
    assert sorted(inputs) == sorted(PLANT_INPUT_PORTS)
    for name in PLANT_INPUT_PORTS:
        assert plant.GetInputPort(name).size() == 1, name
    for name, size in OUTPUT_SIZES.items():
        assert plant.GetOutputPort(name).size() == size, name


def test_contract_outputs_do_not_feed_through(plant):
    # Trackers and the speed controller have direct feedthrough; a plant that did too would close
    # an algebraic loop.
    for output in PLANT_OUTPUT_PORTS:
        for command in PLANT_INPUT_PORTS:
            assert not plant.HasDirectFeedthrough(
                plant.GetInputPort(command).get_index(), plant.GetOutputPort(output).get_index()
            ), (command, output)


def test_set_initial_state_round_trip(plant):
    context = plant.CreateDefaultContext()
    x = np.array([3.0, 4.0, -0.5, 0.1])
    plant.set_initial_state(context, x, -1.2)

    def out(name):
        return plant.GetOutputPort(name).Eval(context)

    tol = ROUND_TRIP_TOL.get(plant.test_name, 0.0)  # no noise by default
    np.testing.assert_allclose(out("true_state"), x, rtol=0.0, atol=tol)
    np.testing.assert_allclose(out("state"), x, rtol=0.0, atol=tol)
    assert out("true_speed")[0] == pytest.approx(-1.2, rel=0.0, abs=tol)
    assert out("speed")[0] == pytest.approx(-1.2, rel=0.0, abs=tol)
    # Same formula on the same floats, but the kinematic plant evaluates it in numpy: 1e-12 m.
    np.testing.assert_allclose(out("front_state"), rear_to_front(x, VEHICLE), rtol=0.0, atol=max(tol, 1e-12))
    # The speed defaults to zero: the machine starts at rest.
    plant.set_initial_state(context, x)
    assert out("true_speed")[0] == pytest.approx(0.0, abs=tol)
