"""GraspNet, CriticNet and PushNet (equivariant, escnn) and their plain twins, with settings, checkpoints, export."""

from epg.models.augmentation import RotatedSample, random_rotation_deg, rotation_augment
from epg.models.checkpoint import (
    export_for_inference,
    load_checkpoint,
    load_weights,
    save_checkpoint,
    strip_escnn_buffers,
)
from epg.models.configuration import ModelSettings
from epg.models.criticnet import CRITIC_INPUTS, CriticNet, draw_grasp
from epg.models.factory import build_criticnet, build_graspnet, build_model, build_pushnet
from epg.models.graspnet import GraspNet
from epg.models.pushnet import PushNet
from epg.models.twins import CriticNetCNN, GraspNetCNN, PushNetCNN

__all__ = [
    "CRITIC_INPUTS", "CriticNet", "CriticNetCNN", "GraspNet", "GraspNetCNN", "ModelSettings", "PushNet",
    "PushNetCNN", "RotatedSample", "build_criticnet", "build_graspnet", "build_model", "build_pushnet",
    "draw_grasp", "export_for_inference", "load_checkpoint", "load_weights", "random_rotation_deg",
    "rotation_augment", "save_checkpoint", "strip_escnn_buffers",
]
