"""The Kinect v2 skeleton: joint names in JointType order and the bones between them."""

from __future__ import annotations

__all__ = ["JOINT_NAMES", "BONES", "NUM_JOINTS", "NUM_BODIES", "joint_index"]

NUM_JOINTS = 25
NUM_BODIES = 6

JOINT_NAMES: tuple[str, ...] = (
    "SpineBase", "SpineMid", "Neck", "Head", "ShoulderLeft", "ElbowLeft", "WristLeft", "HandLeft",
    "ShoulderRight", "ElbowRight", "WristRight", "HandRight", "HipLeft", "KneeLeft", "AnkleLeft",
    "FootLeft", "HipRight", "KneeRight", "AnkleRight", "FootRight", "SpineShoulder",
    "HandTipLeft", "ThumbLeft", "HandTipRight", "ThumbRight",
)

# (parent, child) pairs of the Kinect v2 body tree rooted at SpineBase: 24 bones.
BONES: tuple[tuple[int, int], ...] = (
    (0, 1), (1, 20), (20, 2), (2, 3),
    (20, 4), (4, 5), (5, 6), (6, 7), (7, 21), (6, 22),
    (20, 8), (8, 9), (9, 10), (10, 11), (11, 23), (10, 24),
    (0, 12), (12, 13), (13, 14), (14, 15),
    (0, 16), (16, 17), (17, 18), (18, 19),
)


def joint_index(name: str) -> int:
    """Index of a joint by its JointType name (e.g. ``"HandRight"`` -> 11)."""
    try:
        return JOINT_NAMES.index(name)
    except ValueError:
        known = ", ".join(JOINT_NAMES)
        raise KeyError(f"unknown Kinect v2 joint {name!r}; known: {known}") from None
