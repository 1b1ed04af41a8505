"""Object masks behind one small interface, so that a policy can run on exact or on imperfect masks.

The paper segments with SAM2, whose weights cannot be fetched here. ``DepthEdgeMasks`` is the stand-in that needs
no learned weights: it splits the height map at depth edges and takes connected components, as a real robot's
depth camera would allow; it merges touching objects of similar height and splits none, so it is imperfect in the
same direction as a weak segmenter.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import cv2
import numpy as np

from epg.sim.camera import Observation


class MaskSource(Protocol):
    def labels(self, obs: Observation) -> np.ndarray:
        """(H, W) uint8 label image: 0 = table, 1..K = masks (ids need not match the simulator's)."""


class SimMasks:
    """The simulator's exact masks (segmentation buffer)."""

    def labels(self, obs: Observation) -> np.ndarray:
        return obs.label.copy()


@dataclass
class DepthEdgeMasks:
    min_height_m: float = 0.004
    """Pixels lower than this are table."""
    edge_jump_m: float = 0.006
    """A height step larger than this between neighbouring pixels separates two masks."""
    min_area_px: int = 12

    def labels(self, obs: Observation) -> np.ndarray:
        h = obs.height_m.astype(np.float32)
        fg = h > self.min_height_m
        gx = np.abs(cv2.Sobel(h, cv2.CV_32F, 1, 0, ksize=3)) / 4.0
        gy = np.abs(cv2.Sobel(h, cv2.CV_32F, 0, 1, ksize=3)) / 4.0
        edges = np.maximum(gx, gy) > self.edge_jump_m
        n, comp = cv2.connectedComponents((fg & ~edges).astype(np.uint8), connectivity=4)
        out = np.zeros(h.shape, dtype=np.uint8)
        k = 0
        for c in range(1, n):
            m = comp == c
            if m.sum() >= self.min_area_px and k < 255:
                k += 1
                out[m] = k
        # give edge pixels of the foreground to the nearest mask, so that masks cover whole objects
        if k:
            dist_src = (out == 0).astype(np.uint8)
            _, idx = cv2.distanceTransformWithLabels(dist_src, cv2.DIST_L2, 3, labelType=cv2.DIST_LABEL_PIXEL)
            ys, xs = np.nonzero(out)
            lut = np.zeros(idx.max() + 1, dtype=np.uint8)
            lut[idx[ys, xs]] = out[ys, xs]
            fill = fg & (out == 0)
            out[fill] = lut[idx[fill]]
        return out


def match_to_truth(pred: np.ndarray, truth: np.ndarray) -> dict[int, int]:
    """Map each predicted mask id to the true object id it overlaps most (0 if it covers mostly table)."""
    out = {}
    for k in np.unique(pred):
        if k == 0:
            continue
        vals, counts = np.unique(truth[pred == k], return_counts=True)
        out[int(k)] = int(vals[np.argmax(counts)])
    return out


MASK_SOURCES = {"sim": SimMasks, "depth": DepthEdgeMasks}
"""The mask sources by their setting's name (``push.masks``, ``evaluate.masks``)."""


def mask_source(name: str) -> MaskSource:
    """The mask source a setting names: "sim" (the simulator's exact masks) or "depth" (``DepthEdgeMasks``, the
    depth-only segmenter with its default thresholds)."""
    if name not in MASK_SOURCES:
        raise ValueError(f"unknown mask source {name!r}; known: {', '.join(repr(k) for k in MASK_SOURCES)}")
    return MASK_SOURCES[name]()
