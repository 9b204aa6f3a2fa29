"""The ``[perception]`` table and the ``[[decoys]]`` of a scenario: what the UAV's camera does.

The table's definition, beside the scenario's others: the detector and the map
in ``perception/`` read it from here, and the scenario needs nothing of theirs.
The attributes' docstrings are the key table of docs/perception.md (``docgen``).
"""

from __future__ import annotations

from dataclasses import dataclass

from marv_mujoco.controllers.params import Obstacle

SOURCES = ("oracle", "perceived")
MAX_RESOLUTION = 4096  # px, either side
# The obstacles' colour in the scene (0..1 each); PerceptionSpec.hue is its hue.
OBSTACLE_RGB = (0.85, 0.25, 0.2)


@dataclass(frozen=True)
class PerceptionSpec:
    """Camera, detector and map of the UAV's top view.

    Attributes:
        enabled: render the UAV's ``down`` camera and run the detector and map.
        obstacles: what the controller avoids: "oracle" (the scenario's obstacles,
            through ``[sensing]``) or "perceived" (the map's confirmed obstacles
            only; with the camera off, none).
        rate_hz: Hz, frames per second; must divide the control rate 1 / T_s.
        resolution: (width, height), px, 1..4096 each.
        hue: rad, the obstacles' hue (their colour, 0.85 0.25 0.2, has 0.08 rad).
        hue_tolerance: rad, accepted hue distance from `hue`.
        min_saturation: HSV saturation a pixel needs, 0..1 (the floor has 0.1).
        min_value: HSV value a pixel needs, 0..1 (shadowed walls keep about 0.3).
        min_radius: m, smallest obstacle radius accepted.
        max_radius: m, largest.
        roundness: largest RMS distance of a blob's far rim from its fitted circle,
            as a fraction of the radius. At 160 x 120 from 1.0-1.6 m, obstacle tops
            of 0.15 m radius score at most 0.035 and of 0.08 m at most 0.066; the
            0.3 m square decoy scores 0.075 or more.
        smoothing: px, width of the box filter applied to the frame before the
            colour test (1: none). It divides white pixel noise by that factor:
            at 3 the detector holds through noise of 32 levels, which breaks it
            unfiltered at 16.
        border: px; a blob this close to the image's edge is cut off and rejected.
        obstacle_height: m, the height of the obstacles' tops, where the camera
            sees them (by default an obstacle's own default height); below the
            camera.
        self_mask_margin: m, how far the mask of the MARV's own bodies (from its
            measured pose and the models' boxes) reaches beyond them.
        confirm_after: detections a track needs before the controller sees it.
        confirm_ratio: the share of the frames that could have shown a track
            (since it appeared) that must have detected it, 0..1.
        gate: m, a detection farther than this from every track starts a new one.
        forget_after: frames a tentative track may go unseen while in view.
        max_tracks: tracks the map holds (also the width of the logged map); a full
            map drops new obstacles and counts them (``map_overflow``).
        max_detections: detections and rejections logged per frame.
        pixel_noise: std of Gaussian noise added to every channel, 8-bit levels.
        drop_rate: probability that a frame is lost, 0..1 (1: the camera is blind).
    """

    enabled: bool = False
    obstacles: str = "oracle"
    rate_hz: float = 5.0
    resolution: tuple[int, int] = (160, 120)
    hue: float = 0.08
    hue_tolerance: float = 0.3
    min_saturation: float = 0.45
    min_value: float = 0.15
    min_radius: float = 0.04
    max_radius: float = 0.6
    roundness: float = 0.07
    smoothing: int = 3
    border: int = 2
    obstacle_height: float = Obstacle.height  # one home: the obstacle's default
    self_mask_margin: float = 0.03
    confirm_after: int = 3
    confirm_ratio: float = 0.5
    gate: float = 0.25
    forget_after: int = 5
    max_tracks: int = 16
    max_detections: int = 8
    pixel_noise: float = 0.0
    drop_rate: float = 0.0

    @property
    def perceived(self) -> bool:
        """The controller avoids the map's obstacles, not the scenario's."""
        return self.obstacles == "perceived"


@dataclass(frozen=True)
class Decoy:
    """A flat patch on the floor, seen by the camera and felt by nothing (a distractor).

    Attributes:
        center: (x, y), m, world.
        size: (length, width), m.
        yaw: rad.
        rgb: colour, 0..1 each (by default the obstacles').
    """

    center: tuple[float, float]
    size: tuple[float, float] = (0.3, 0.3)
    yaw: float = 0.0
    rgb: tuple[float, float, float] = OBSTACLE_RGB
