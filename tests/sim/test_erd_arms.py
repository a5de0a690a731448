"""Every arm of example-robot-data light enough for a shipped vehicle hovers, unedited.

The arms are taken as they are (the registry names, or the URDF file path as a
user would pass it), each on the lightest shipped vehicle whose rotors hover it
within ``HOVER_LIMIT`` of their thrust; the heavier ones must be refused by the
thrust check on every vehicle. Which arms fall on which side is asserted, so
that a change in the masses, the vehicles or the list shows up here.
"""

from __future__ import annotations

import json
import warnings
from importlib.metadata import distribution
from pathlib import Path

import pytest

from sim.cli.uam import main
from uam_pin import UAM, ThrustToWeightError
from uam_pin.arms import KNOWN_VEHICLES

ROBOTS = Path(
    distribution("example-robot-data").locate_file("cmeel.prefix/share/example-robot-data/robots")
)
PENDULUMS = ROBOTS / "double_pendulum_description/urdf"

#: The fixed-base manipulators of example-robot-data (legged robots, hands and
#: humanoids are not arms), by registry name or by file.
ARMS = {
    "so100": "so100",
    "so101": "so101",
    "flying_arm_2": "flying_arm_2",
    "z1": "z1",
    "double_pendulum": ROBOTS / "double_pendulum_description/urdf/double_pendulum.urdf",
    "double_pendulum_continuous": ROBOTS
    / "double_pendulum_description/urdf/double_pendulum_continuous.urdf",
    "double_pendulum_simple": ROBOTS
    / "double_pendulum_description/urdf/double_pendulum_simple.urdf",
    "asr_twodof": ROBOTS / "asr_twodof_description/urdf/TwoDofs.urdf",
    "finger_edu": ROBOTS / "finger_edu_description/robots/finger_edu.urdf",
    "hextilt_flying_arm_5": ROBOTS / "hextilt_description/urdf/hextilt_flying_arm_5.urdf",
    "kinova": ROBOTS / "kinova_description/robots/kinova.urdf",
    "ur3": ROBOTS / "ur_description/urdf/ur3_robot.urdf",
    "ur5": ROBOTS / "ur_description/urdf/ur5_robot.urdf",
    "ur10": ROBOTS / "ur_description/urdf/ur10_robot.urdf",
    "xarm7": ROBOTS / "xarm_description/urdf/xarm7.urdf",
}
#: Vehicles that can carry an arm, lightest first (the IBVS vehicle is a camera platform).
VEHICLES = ("thesis", "hexarotor")
#: What the thrust check decides today (mass of the arm as composed, kg).
EXPECTED_VEHICLE = {
    "so100": "thesis",  # 0.78
    "so101": "thesis",  # 0.63
    "flying_arm_2": "thesis",  # 0.40 (Borinot's hexarotor base is not carried)
    "double_pendulum": "thesis",  # 0.70
    "double_pendulum_continuous": "thesis",
    "double_pendulum_simple": "thesis",  # 0.60
    "asr_twodof": "hexarotor",  # 2.10
    "finger_edu": "hexarotor",  # 2.34
    "hextilt_flying_arm_5": "hexarotor",  # 1.69
    "kinova": "hexarotor",  # 4.84
    "z1": "hexarotor",  # 5.22
    "ur3": None,  # 10.6 kg: too heavy for every shipped vehicle
    "ur5": None,
    "ur10": None,
    "xarm7": None,
}


def _carrier(arm) -> str | None:
    """The lightest shipped vehicle that hovers ``arm`` within the thrust limit."""
    for vehicle in VEHICLES:
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")  # unbounded-joint notes: tested elsewhere
                UAM.load(vehicle=vehicle, arm=arm)
        except ThrustToWeightError:
            continue
        return vehicle
    return None


def test_the_vehicles_are_the_shipped_ones():
    assert set(VEHICLES) == set(KNOWN_VEHICLES) - {"ibvs"}


@pytest.mark.parametrize("name", sorted(ARMS))
def test_each_arm_hovers_on_the_lightest_vehicle_that_carries_it(name, tmp_path):
    vehicle = _carrier(ARMS[name])
    assert vehicle == EXPECTED_VEHICLE[name]
    if vehicle is None:
        return  # refused with a clear ThrustToWeightError on every vehicle (checked above)
    out = tmp_path / "run"
    args = ["run", "hover", "--vehicle", vehicle, "--arm", str(ARMS[name]), "--duration", "1",
            "--out", str(out), "--quiet", "--no-plots", "--no-replay"]  # fmt: skip
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        assert main(args) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "completed"
    assert summary["metrics"]["max_position_error_m"] < 0.05, summary["metrics"]
