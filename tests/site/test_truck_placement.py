"""The truck placed anew for a shift (issue 14): the site file's truck_placement section, the rigid
move of the truck and its unloading pose, seeded draws and the poses file."""

import math

import numpy as np
import pytest
import yaml

from wl_drake.model import axle_points
from wl_drake.site import ConfigError, ScenarioError, load_scenario, scenario_from_dict
from wl_drake.site.scenario import TruckPlacement
from wl_drake.site.truck import TruckPose, draw_truck_poses, load_truck_poses, place_truck, site_truck_pose

pytestmark = pytest.mark.unit

REGION = TruckPlacement(region=[2.2, 5.2, 11.0, 14.0], yaw_range=0.5)


def _truck(scenario):
    return next(o for o in scenario.obstacles if o.name == "truck")


def test_the_section_is_optional_and_not_in_the_hash():
    """Where a shift draws its trucks is no plan's business: a site's plans match it with or without the
    section (a shift's identity holds the trucks drawn)."""
    scenario = load_scenario("paper")
    assert not scenario.truck_placement.given()
    data = scenario.to_dict()
    with_section = scenario_from_dict({**data, "truck_placement": {"region": [2.2, 5.2, 11.0, 14.0], "yaw_range": 0.5}})
    assert with_section.truck_placement == REGION
    assert with_section.sha256() == scenario.sha256()
    assert scenario_from_dict({**data, "truck_placement": {}}).sha256() == scenario.sha256()
    nearer = scenario_from_dict({**data, "safety_distance": 0.9})
    assert nearer.sha256() != scenario.sha256()  # what a plan depends on is in it


def test_the_shipped_sites_place_their_trucks_where_the_documented_shifts_did():
    assert load_scenario("default").truck_placement == TruckPlacement([-1.5, 1.5, 16.5, 19.5], 0.5)
    assert load_scenario("quarry").truck_placement == TruckPlacement([13.6, 16.6, -14.5, -11.5], 0.5)


@pytest.mark.parametrize(
    "section, where, problem",
    [
        ({"region": [5.0, 2.0, 11.0, 14.0]}, "truck_placement.region", "x0 < x1"),
        ({"region": [1.0, 2.0, 3.0]}, "truck_placement.region", "expected 4 numbers"),
        ({"region": [1.0, 2.0, 3.0, 4.0], "yaw_range": -0.1}, "truck_placement.yaw_range", "must be in"),
        ({"region": [1.0, 2.0, 3.0, "a"]}, "truck_placement.region[3]", "expected a number"),
        ({"regoin": [1.0, 2.0, 3.0, 4.0]}, "truck_placement.regoin", "did you mean 'region'"),
    ],
)
def test_bad_sections_are_refused_naming_the_field(section, where, problem):
    with pytest.raises(ScenarioError) as e:
        scenario_from_dict({**load_scenario().to_dict(), "truck_placement": section}, source="site.yaml")
    assert str(e.value).startswith(f"site.yaml: {where}: ") and problem in str(e.value)


def test_a_region_needs_a_truck(tmp_path):
    data = load_scenario().to_dict()
    data["obstacles"] = [o for o in data["obstacles"] if o["name"] != "truck"]
    with pytest.raises(ScenarioError, match="no obstacle named 'truck'"):
        scenario_from_dict({**data, "truck_placement": {"region": [2.0, 5.0, 11.0, 14.0]}})


def test_the_unloading_pose_moves_rigidly_with_the_truck():
    scenario = load_scenario()
    pose = TruckPose(4.1, 12.6, site_truck_pose(scenario).yaw + 0.3)
    placed = place_truck(scenario, pose)
    truck = _truck(placed)
    assert truck.center == [4.1, 12.6] and truck.yaw == pytest.approx(pose.yaw)
    assert [o.name for o in placed.obstacles] == [o.name for o in scenario.obstacles]

    # The same placement in the truck's own frame: distance and bearing of every axle point kept.
    def local(s):
        t = _truck(s)
        c, sn = math.cos(t.yaw), math.sin(t.yaw)
        pts = np.array(axle_points(np.asarray(s.unloading_pose, float), s.vehicle)) - np.asarray(t.center)
        return pts @ np.array([[c, -sn], [sn, c]])

    np.testing.assert_allclose(local(placed), local(scenario), atol=1e-12)
    assert placed.unloading_pose[3] == scenario.unloading_pose[3]
    assert place_truck(scenario, site_truck_pose(scenario)).unloading_pose == pytest.approx(scenario.unloading_pose)


def test_a_truck_on_the_pile_is_refused_with_the_reason():
    scenario = load_scenario()
    pile = next(o for o in scenario.obstacles if o.name == "pile")
    with pytest.raises(ValueError, match="unloading_pose: .* obstacle 'pile'"):
        # The truck 5.7 m beyond the pile's centre, yaw as in the file: its unloading pose is in the pile.
        truck = site_truck_pose(scenario)
        offset = np.asarray(scenario.unloading_pose[:2]) - np.array([truck.x, truck.y])
        place_truck(scenario, TruckPose(pile.center[0] - offset[0], pile.center[1] - offset[1], truck.yaw))


def test_draws_are_seeded_inside_the_region_and_independent_of_n():
    scenario = load_scenario()
    poses = draw_truck_poses(scenario, 50, seed=3, placement=REGION)
    assert draw_truck_poses(scenario, 20, seed=3, placement=REGION) == poses[:20]
    assert draw_truck_poses(scenario, 20, seed=4, placement=REGION) != poses[:20]
    xs, ys, yaws = (np.array([getattr(p, k) for p in poses]) for k in ("x", "y", "yaw"))
    assert xs.min() >= 2.2 and xs.max() <= 5.2 and ys.min() >= 11.0 and ys.max() <= 14.0
    assert np.abs(yaws - site_truck_pose(scenario).yaw).max() <= 0.5
    assert xs.max() - xs.min() > 2.0  # spread over the region, not one point
    with pytest.raises(ValueError, match="no truck_placement region"):
        draw_truck_poses(load_scenario("paper"), 3, seed=0)


def test_the_poses_file(tmp_path):
    path = tmp_path / "trucks.yaml"
    path.write_text(yaml.safe_dump({"poses": [{"x": 3.7, "y": 12.2, "yaw": 3.1}, {"x": 4.0, "y": 12.0, "yaw": 3.3}]}))
    assert load_truck_poses(path) == [TruckPose(3.7, 12.2, 3.1), TruckPose(4.0, 12.0, 3.3)]
    path.write_text(yaml.safe_dump({"poses": [{"x": 3.7, "y": 12.2}]}))
    with pytest.raises(ConfigError, match=r"poses\[0\]\.yaw: missing required field"):
        load_truck_poses(path)
    path.write_text(yaml.safe_dump({"poses": []}))
    with pytest.raises(ConfigError, match="at least one pose"):
        load_truck_poses(path)
