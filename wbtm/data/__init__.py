"""Recordings in and out: the Video object, the Watch-n-Patch file layout, datasets and splits,
Kinect camera geometry and the data errors. Nothing here runs a model or extracts features."""

from wbtm.data.camera import Intrinsics, KinectCamera
from wbtm.data.dataset import (
    Dataset,
    Scene,
    open_dataset,
    write_class_names,
    write_dataset_meta,
    write_split,
)
from wbtm.data.errors import DataError, DataWarning
from wbtm.data.recording import load_video, write_video
from wbtm.data.skeleton import BONES, JOINT_NAMES, NUM_BODIES, NUM_JOINTS, joint_index
from wbtm.data.video import ActionSpan, Annotations, Forgotten, ObjectTrack, Video

__all__ = [
    "ActionSpan", "Annotations", "BONES", "DataError", "DataWarning", "Dataset", "Forgotten",
    "Intrinsics", "JOINT_NAMES", "KinectCamera", "NUM_BODIES", "NUM_JOINTS", "ObjectTrack",
    "Scene", "Video", "joint_index", "load_video", "open_dataset", "write_class_names",
    "write_dataset_meta", "write_split", "write_video",
]
