"""Settings of step 2 (params.yaml section ``push``): PushNet's contextual bandit and the decision rule."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class PushSettings:  # step 2 (train_push) and the decision rule (evaluation)
    max: int = 5  # pushes allowed per target before the grasp is forced (paper: 5); 0 = never push
    """Pushes allowed per target before the grasp is forced (paper: 5); 0 = never push."""
    tau: float = 0.8  # chance of success at which the policy grasps instead of pushing
    """The decision rule grasps instead of pushing when the grasp's chance of success is at least ``tau``: at or
    above the CriticNet score that ``train_push`` calibrates to this chance on held-out training scenes (the score
    itself where ``calibration_targets`` is 0)."""
    calibration_targets: int = 150  # held-out training goals that calibrate CriticNet's score of a tau chance
    """Goals of held-out training scenes on which ``train_push`` tries GraspNet's grasp and scores it with the
    fine-tuned CriticNet: the lowest score whose fitted chance of success reaches ``tau`` becomes the rule's
    threshold (kept in the CriticNet checkpoint; ``epg.evaluation.gate``, as the baselines' thresholds). 0: the
    rule compares the score with ``tau`` itself."""
    calibration_min_objects: int = 10
    calibration_max_objects: int = 25
    """Object counts of the calibration's training piles (Table I's range)."""
    steps: int = 600  # bandit steps (paper: 2000)
    """Bandit steps, one push and one PushNet update each (paper: 2000)."""
    epsilon_start: float = 0.5
    epsilon_end: float = 0.05
    epsilon_decay_steps: int = 400
    """Exploration: epsilon falls linearly from start to end over this many steps, then stays."""
    lr: float = 1e-4  # PushNet
    """PushNet's Adam learning rate."""
    critic_lr: float = 1e-5  # CriticNet fine-tuning
    """CriticNet's fine-tuning learning rate (MSE on the imagined grasps and their outcomes)."""
    huber_delta: float = 1.0
    """delta of eq. 3's Huber loss."""
    batch_size: int = 2
    """Transitions per PushNet update: the newest and ones drawn from the replay of recent pushes."""
    twin_batch_size: int = 8  # the non-equivariant twin's PushNet batch (the C6 PushNet's is batch_size)
    """``batch_size`` of a non-equivariant twin's PushNet (the same pushes, more replayed ones per update); the
    equivariant PushNet ignores it. 8, not 2: at 2 the twin's greedy pushes fell behind random ones (README)."""
    replay_size: int = 500
    critic_batch_size: int = 8
    """Imagined grasps per CriticNet fine-tuning step (drawn from a replay of the same size)."""
    min_objects: int = 5
    max_objects: int = 15
    """Training scenes (training objects): object count drawn in [min, max]. Fewer than 5 rarely makes a grasp
    fail; the paper's step-1 scenes hold 2-15."""
    masks: str = "sim"  # sim (exact) or depth (depth-only segmenter)
    """Mask source: "sim" (the simulator's exact masks) or "depth" (DepthEdgeMasks, no learned weights)."""
    reach_m: float = 0.12
    """Candidate pushes start within this distance of the target's centre."""
    eval_targets: int = 40  # held-out targets of the push-gain check (PushNet vs random vs no push)
    """Held-out targets (test objects, first imagined grasp fails) of the push-gain check at the end."""
    eval_objects: tuple[int, ...] = (10, 15)
    """Object counts of the check's scenes (used in turn)."""
    workers: int = 0  # the check's scenes and the calibration's piles run as tasks; 0 = all cores; same results
    """Workers of the push-gain check and of the threshold calibration (their scenes and piles are tasks on the
    executor); 0 = all cores. The bandit itself is one sequential loop. The results do not depend on it."""
    accelerator: str = "auto"
    twin_rotations: int = 1  # the non-equivariant twin's rotated copies per push (6: 60 degrees apart, 3x the time)
    """Rotated copies of each sample in a non-equivariant twin's update (6: the C6 orbit, 60 degrees apart; 1: one
    random rotation). The equivariant PushNet ignores it."""
    seed: int = 0
    threads: int = 2
    precision: str = "bf16"  # PushNet's updates in bfloat16 mixed precision (1.4-1.6x on 2 cores); fp32
    """Arithmetic of PushNet's bandit updates: "bf16" (convolutions in bfloat16 under autocast, the loss and the
    weights in float32; ``epg.precision``) or "fp32". PushNet's maps for a greedy choice are float32 either way."""

    def validate(self) -> PushSettings:
        from epg.devices import ACCELERATORS

        if self.max < 0:
            raise ValueError(f"push.max must be >= 0 (got {self.max}); 0 = never push")
        if not 0.0 <= self.tau <= 1.0:
            raise ValueError(f"push.tau must be in [0, 1] (got {self.tau})")
        for name in ("steps", "batch_size", "twin_batch_size", "replay_size", "critic_batch_size", "threads"):
            if getattr(self, name) < 1:
                raise ValueError(f"push.{name} must be >= 1 (got {getattr(self, name)})")
        if not 0.0 <= self.epsilon_end <= self.epsilon_start <= 1.0:
            raise ValueError(f"need 0 <= push.epsilon_end <= push.epsilon_start <= 1 (got {self.epsilon_end}, "
                             f"{self.epsilon_start})")
        if self.calibration_targets < 0:
            raise ValueError(f"push.calibration_targets must be >= 0 (got {self.calibration_targets}); 0 = no "
                             "calibration")
        if not 2 <= self.calibration_min_objects <= self.calibration_max_objects <= 40:
            raise ValueError(f"need 2 <= push.calibration_min_objects <= push.calibration_max_objects <= 40 (got "
                             f"{self.calibration_min_objects}, {self.calibration_max_objects})")
        if not 2 <= self.min_objects <= self.max_objects <= 40:
            raise ValueError(f"need 2 <= push.min_objects <= push.max_objects <= 40 (got {self.min_objects}, "
                             f"{self.max_objects})")
        if self.masks not in ("sim", "depth"):
            raise ValueError(f"push.masks must be 'sim' or 'depth' (got {self.masks!r})")
        if self.lr <= 0 or self.critic_lr < 0 or self.huber_delta <= 0 or self.reach_m <= 0:
            raise ValueError("push.lr, push.huber_delta and push.reach_m must be positive, push.critic_lr >= 0")
        if self.workers < 0:
            raise ValueError(f"push.workers must be >= 0 (got {self.workers}); 0 = all cores")
        if self.eval_targets < 0 or any(n < 2 for n in self.eval_objects):
            raise ValueError("push.eval_targets must be >= 0 and push.eval_objects counts >= 2")
        if self.accelerator not in ACCELERATORS:
            raise ValueError(f"push.accelerator must be one of {ACCELERATORS} (got {self.accelerator!r})")
        from epg.precision import check_precision

        check_precision(self.precision, "push.precision")
        return self

    def epsilon(self, step: int) -> float:
        f = min(1.0, step / max(1, self.epsilon_decay_steps))
        return self.epsilon_start + f * (self.epsilon_end - self.epsilon_start)
