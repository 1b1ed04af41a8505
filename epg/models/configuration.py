"""Settings of the three networks (GraspNet, CriticNet, PushNet) and of their non-equivariant twins.

The defaults are sized for a 2-core CPU (one full decision, GraspNet + PushNet + CriticNet on a 128 x 128
observation, in well under 0.3 s). The paper does not publish its widths; the comments give the sizes of the
equivariant grasping references it builds on (about 2-4x wider), which is what "paper size" means below.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields

HEIGHT_SCALE_PER_M = 20.0
"""Every net multiplies its height-map input (metres) by this first, so that a 5 cm object reads as 1.0."""


@dataclass(frozen=True)
class ModelSettings:  # the nets' image size is sim.image_size, not a key of this section
    equivariant: bool = True  # false: the non-equivariant twins, trained with rotation augmentation (ablation)
    """Build the C_N-equivariant escnn networks (True) or their plain-torch twins of similar parameter count."""

    group_order: int = 6
    """N of the rotation group C_N. The paper uses C6; N must be even and divide both orientation counts' periods
    (36 grasp orientations over 360 degrees, ``n_push_orientations`` over 360)."""

    image_size: int = 128
    """Side of the square height map in pixels; must be divisible by 2 ** (levels - 1) of every U-Net and by
    2 ** len(critic_widths) of CriticNet so that max pooling stays exactly equivariant to 180 degrees."""

    n_grasp_orientations: int = 18
    """Grasp-map channels over [0, 180) degrees (10 degrees apart); must match ``ActionSpace.n_grasp``."""

    n_push_orientations: int = 18
    """Push-map channels over [0, 360) degrees (20 degrees apart); must match ``ActionSpace.n_push``."""

    kernel_size: int = 3
    """Odd spatial kernel size of every convolution (5 would be somewhat more accurate at 60 degrees, ~2.5x slower)."""

    unet_convs_per_level: int = 1
    """Conv+ReLU layers per level in every U-Net (encoder and decoder). Paper-size U-Nets would use 2."""

    grasp_widths: tuple[int, ...] = (8, 16, 32, 32)
    """GraspNet U-Net: regular fields (|C_N| channels each) per resolution level, full resolution first.
    Paper size would be about (16, 32, 64, 128)."""

    critic_widths: tuple[int, ...] = (8, 16, 32)
    """CriticNet ResNet: regular fields per stage, each stage after a 2x max pooling. Paper size: a ResNet-18-like
    (16, 32, 64, 128)."""

    critic_blocks: int = 1
    """Residual blocks (two convolutions each) per CriticNet stage. Paper size: 2."""

    push_unet1_widths: tuple[int, ...] = (8, 16, 16, 32)
    """PushNet U-Net1 (depth + target mask -> per-pixel features): regular fields per level. Paper size ~ 2x."""

    push_unet2_widths: tuple[int, ...] = (8, 16, 16, 32)
    """PushNet U-Net2 (U-Net1 features + graph features -> push Q-maps): regular fields per level."""

    push_graph_fields: int = 8
    """Regular fields of the graph-node features after the equivariant graph attention layer."""

    graph_edge_threshold_px: float = 48.0
    """The target node connects to every object whose mask centroid lies within this many pixels of the target's
    centroid (48 px = 15 cm at 128 px over a 0.4 m workspace). The paper does not give its threshold."""

    def validate(self) -> ModelSettings:
        """Raise ValueError naming the first invalid field; return self so calls can be chained."""
        n = self.group_order
        if n < 2 or n % 2 or 36 % n:
            raise ValueError(f"group_order must be even and divide 36 (grasp representation), got {n}")
        if self.n_grasp_orientations % (n // 2):
            raise ValueError(f"n_grasp_orientations must be a multiple of group_order / 2 = {n // 2}, "
                             f"got {self.n_grasp_orientations}")
        if self.n_push_orientations % n:
            raise ValueError(f"n_push_orientations must be a multiple of group_order = {n}, "
                             f"got {self.n_push_orientations}")
        if self.kernel_size < 1 or self.kernel_size % 2 == 0:
            raise ValueError(f"kernel_size must be a positive odd number, got {self.kernel_size}")
        for name in ("grasp_widths", "critic_widths", "push_unet1_widths", "push_unet2_widths"):
            widths = getattr(self, name)
            if len(widths) < 1 or any(int(w) != w or w < 1 for w in widths):
                raise ValueError(f"{name} must be a non-empty tuple of positive integers, got {widths}")
        for name in ("unet_convs_per_level", "critic_blocks", "push_graph_fields"):
            if getattr(self, name) < 1:
                raise ValueError(f"{name} must be >= 1, got {getattr(self, name)}")
        if self.graph_edge_threshold_px < 0:
            raise ValueError(f"graph_edge_threshold_px must be >= 0, got {self.graph_edge_threshold_px}")
        divisor = self.spatial_divisor
        if self.image_size < divisor or self.image_size % divisor:
            raise ValueError(f"image_size must be a positive multiple of {divisor} (the deepest pooling), "
                             f"got {self.image_size}")
        return self

    @property
    def spatial_divisor(self) -> int:
        """Image sides must be multiples of this for every pooling to tile the image exactly."""
        levels = max(len(self.grasp_widths), len(self.push_unet1_widths), len(self.push_unet2_widths)) - 1
        return max(2 ** levels, 2 ** len(self.critic_widths))

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict) -> ModelSettings:
        """Inverse of ``to_dict`` (lists from YAML/JSON become tuples); unknown keys raise ValueError."""
        known = {f.name for f in fields(cls)}
        unknown = set(d) - known
        if unknown:
            raise ValueError(f"unknown ModelSettings fields: {sorted(unknown)}")
        return cls(**{k: tuple(v) if isinstance(v, list) else v for k, v in d.items()}).validate()
