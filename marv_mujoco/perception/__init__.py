"""The UAV's top view in the loop: camera frames -> detections -> map -> the controller's obstacles.

``spec`` (the scenario's tables), ``camera`` (pinhole geometry), ``detect``
(pixels to obstacles) and ``obstacle_map`` (fusion, confirmation) are pure
numpy and scipy; ``render`` draws the frames with MuJoCo and ``pipeline``
runs them once per frame period for the runner. Nothing here reads the
simulator's ground truth for the controller: segmentation and the true poses
are for evaluation and the log only. Importing the package imports no MuJoCo.
"""


class PerceptionSetupError(RuntimeError):
    """No off-screen OpenGL context for the camera; the message says what to set."""


class BlindCameraError(RuntimeError):
    """A frame that cannot show the floor: the run stops with status ``error``, its log kept."""
