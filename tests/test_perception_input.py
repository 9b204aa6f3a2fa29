"""[perception] and [[decoys]] values outside what they mean are refused in one line."""

import tomllib

import pytest

from marv_mujoco import scenario as scn


def _doc():
    return tomllib.loads(scn.dumps(scn.load("paper-circle-perceived")))


@pytest.mark.parametrize("rgb", [[5.0, 0.0, 0.0], [0.5, -0.1, 0.2], [0.2, 0.2, 1.01]])
def test_a_decoy_colour_outside_0_to_1_is_refused(rgb):
    doc = _doc()
    doc["decoys"][0]["rgb"] = rgb
    with pytest.raises(scn.ScenarioError, match=r"decoys\[0\]\.rgb = .*(each within 0\.\.1|>= 0)"):
        scn.parse(doc, "bad.toml")


def test_a_decoy_colour_is_checked_without_a_perception_table_too():
    doc = _doc()
    del doc["perception"]
    doc["decoys"][0]["rgb"] = [5.0, 0.0, 0.0]
    with pytest.raises(scn.ScenarioError, match=r"decoys\[0\]\.rgb"):
        scn.parse(doc, "bad.toml")


def test_obstacle_tops_above_the_camera_are_refused_naming_the_camera_altitude():
    doc = _doc()
    doc["perception"]["obstacle_height"] = 1.3  # the camera is at 1.299 - 0.04 m
    with pytest.raises(scn.ScenarioError,
                       match=r"perception\.obstacle_height = 1\.3: must be below the UAV "
                             r"camera, at 1\.26 m \(the UAV flies at shape\.rho sin\(shape\.beta\)"
                             r" = 1\.3 m, its camera 0\.04 m lower\)"):
        scn.parse(doc, "bad.toml")
    doc["perception"]["obstacle_height"] = 1.2
    assert scn.parse(doc, "ok.toml").perception.obstacle_height == 1.2


def test_a_low_formation_refuses_the_default_height_only_with_the_camera_on():
    doc = _doc()
    doc["shape"]["beta"] = 0.2  # rad: the UAV at 1.5 sin(0.2) = 0.30 m
    with pytest.raises(scn.ScenarioError, match="perception.obstacle_height = 0.35"):
        scn.parse(doc, "bad.toml")
    doc["perception"]["enabled"] = False
    scn.parse(doc, "ok.toml")


def test_the_obstacle_height_has_one_home():
    from marv_mujoco.controllers.params import Obstacle
    from marv_mujoco.scenario.perception import PerceptionSpec

    assert PerceptionSpec().obstacle_height == Obstacle(0.0, 0.0).height
    # A changed obstacle default reaches perception: the field's default is the obstacle's.
    assert PerceptionSpec.__dataclass_fields__["obstacle_height"].default is Obstacle.height


def test_the_perception_key_table_is_generated_from_the_dataclass():
    import dataclasses
    from pathlib import Path

    from marv_mujoco import docgen
    from marv_mujoco.scenario.perception import PerceptionSpec

    page = (Path(__file__).parent.parent / "docs" / "perception.md").read_text()
    assert "<!-- generated: perception-keys -->" in page
    table = docgen.BLOCKS["perception-keys"]()
    for f in dataclasses.fields(PerceptionSpec):
        assert f"| `{f.name}` | " in table
    assert "| `obstacle_height` | 0.35 |" in table and "| `resolution` | [160, 120] |" in table

    @dataclasses.dataclass
    class Undocumented:
        """No entry for b.

        Attributes:
            a: m, one.
        """

        a: float = 1.0
        b: float = 2.0

    with pytest.raises(KeyError, match="documents no b"):
        docgen.attribute_docs(Undocumented)
