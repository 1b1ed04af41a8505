"""Settings of the baselines (params.yaml ``baselines``): Xu et al. 2021 and Wang et al. 2022, trained in our
simulator on our objects. Values follow the papers where they describe the method (sources: Xu et al. 2021,
arXiv 2103.05405, Sec. III and IV-B; Wang et al. 2022, arXiv 2203.02511, Sec. III); the budget is ours."""

from __future__ import annotations

from dataclasses import dataclass

METHODS = ("xu2021", "wang2022")


@dataclass
class BaselineSettings:  # Xu et al. 2021 and Wang et al. 2022 in our simulator (epg/baselines; sources: docstrings)
    steps: int = 400  # simulated actions per baseline, its three stages together (paper profile: 6000)
    """Simulated actions (grasps and pushes) of training, all stages together: the budget each baseline gets."""
    grasp_fraction: float = 0.4  # grasp-only stage (Xu III-A), then the push stage (III-B), the rest alternates
    # (III-C)
    """Share of ``steps`` in the grasp-only stage (Xu Sec. III-A: goal-conditioned grasping with relabelling)."""
    push_fraction: float = 0.3
    """Share in the push stage with the grasp net frozen as discriminator (Xu Sec. III-B); the rest alternates
    (Xu Sec. III-C)."""
    alternate_every: int = 25
    """Actions between switching the learning net in the alternating stage (Xu switches by hand, 500 push and
    1000 grasp episodes)."""
    gamma: float = 0.5  # Xu: VPG's discount
    """Discount of the Q targets (Xu, as VPG)."""
    lr: float = 1.0e-4  # Xu: Adam 1e-4, weight decay 2e-5
    """Adam, both nets (Xu: lr 1e-4, weight decay 2e-5, betas 0.9/0.99)."""
    weight_decay: float = 2.0e-5
    epsilon_start: float = 0.5  # Xu: 0.5 annealed to 0.1
    """Epsilon-greedy exploration, annealed linearly to ``epsilon_end`` over the training steps (Xu: 0.5 to 0.1)."""
    epsilon_end: float = 0.1
    grasp_q_threshold: float = 0.8  # grasp when the goal's best grasp Q reaches it (Xu: 1.8 of a maximum of 2;
    # EPG: push.tau); the evaluation's where it is not calibrated (calibration_success 0, or under 10 gate trials)
    """Grasp when the best goal grasp Q reaches this, else push (in training; in the evaluation where the
    threshold is not calibrated, see ``calibration_success``). Xu's paper grasps at Q > 1.8 with a grasp reward
    of 1 and discount 0.5 (a maximum of 2: 90 %), its test code at 1.5 (75 %); our grasp is terminal, so Q
    estimates the chance of lifting the goal, and 0.8 is EPG's ``push.tau`` (a chance of success)."""
    push_gain_margin: float = 0.1  # push reward +0.5 when the goal's grasp Q rises by more (Xu Eq. 5)
    """A push earns +0.5 when the goal's best grasp Q rises by more than this and the scene changed, -0.5 when
    nothing moved, 0 otherwise (Xu Eq. 5, Wang Eqs. 1-3)."""
    max_pushes: int = 5
    """Pushes per goal before the grasp is forced, in training (Xu: 5)."""
    stale_actions: int = 10  # a new scene after 10 actions in a row that changed nothing (VPG)
    """A new scene after this many actions in a row that changed nothing (failed grasps, pushes that moved
    nothing), as VPG restarts a scene (Zeng et al. 2018)."""
    min_objects: int = 5
    max_objects: int = 15
    replay_size: int = 500
    """Past transitions kept; each update adds one drawn with probability proportional to its last |TD error|
    (Xu: prioritised replay of one past sample per step)."""
    mixed_push_steps: int = 600  # our bandit's steps against Wang's grasp module (as EPG's own push.steps)
    """Bandit steps of our PushNet against Wang's grasp module (the "Wang (grasp) + ours (push)" row); EPG's own
    PushNet gets ``push.steps``. The default is EPG's budget (issue 20: "with the main PushNet's bandit budget"): at
    100 steps that PushNet freed 19 of 40 push-gain targets against 28 for random pushes (p = 0.035)."""
    warm_start_steps: int = 1500  # supervised steps on the grasp store's trials first (0: none); 2.7 min
    """Supervised steps of the grasp net on the grasp store's labelled trials before the online stages
    (``epg.baselines.warm_start``), standing in for the originals' ImageNet-pretrained trunks and Xu's
    pretrained explorer, which cannot be downloaded here. 0: none; a difference from both papers. Measured on the
    default store (Xu's net, batch 16, 64 px windows): held-out ranking AUC 0.59 before, 0.88 after 500 steps,
    0.90 after 1,000."""
    warm_start_batch: int = 16
    warm_start_lr: float = 1.0e-3
    warm_start_crop_px: int = 64  # windows around each grasp (the net's receptive field: 45 px); 0: whole images
    """The warm start trains on this square window of each trial's observation centred on its grasp (the grasp
    net is fully convolutional with a 45 px receptive field, so the window's Q is the whole image's up to the
    rotation's resampling, ``epg.baselines.warm_start``), about 4x cheaper than the whole 128 px image. 0: whole
    images."""
    wang_goal_input: bool = False  # Wang's public code: goal-agnostic nets, the goal mask masks the grasp Q
    """Wang et al. 2022's nets read the goal mask as an input channel (its paper's "Ours (mask)" variant). False,
    as its public code (main branch) does: goal-agnostic nets, the grasp Q masked to the goal in every stage and
    the goal entering only through that mask and the push reward."""
    wang_relaxed_grasp: bool = False  # Wang's paper, Sec. III-A: grasp the peak of all Q values in training
    """Wang's training grasps act on the peak of the grasp Q over all objects (its paper's relaxation, Sec.
    III-A); False: on the goal's mask, as its code multiplies the grasp Q by the goal mask in every stage."""
    gate_targets: int = 150  # greedy and random grasp trials on held-out training scenes (epg.baselines.gate)
    """Goals of held-out training scenes on which the trained grasp net's greedy grasp and a random grasp on the
    goal's mask are tried (the learning gate, ``epg.baselines.gate``); their greedy trials calibrate the grasp
    threshold. 0: neither (the threshold is ``grasp_q_threshold``)."""
    gate_min_objects: int = 10  # the gate's piles: the evaluation's densities (10-25), of training objects
    gate_max_objects: int = 25
    """Objects in the gate's piles (training objects, fresh seeds): the evaluation's densities, so that the
    calibrated threshold is set where the rule is used (on 5-15-object piles a warm-started net's greedy grasps
    succeed so often that any Q passes)."""
    calibration_success: float = 0.8  # the calibrated threshold: the score whose fitted chance of success is this
    """The calibrated grasp threshold is the lowest score (Q clipped to [0, 1]) whose chance of success, fitted by
    a logistic curve on the gate's greedy trials, is at least this (EPG grasps when CriticNet's score, a chance
    of success, reaches push.tau, 0.8); where no score gets there, the highest score with 10 trials at or above
    it (the net's surest grasps, ``epg.baselines.gate.calibrate``). 0: no calibration."""
    workers: int = 0  # the gate's piles run as tasks on the executor; 0 = all cores; results do not depend on it
    """Workers of the gate (its piles are tasks on the executor, ``epg.evaluation.gate_tasks``); 0 = all cores.
    The online training itself is one sequential loop. The results do not depend on it."""
    seed: int = 0
    threads: int = 2
    precision: str = "bf16"  # the Q-nets' trunks in bfloat16 (1.6x per 18-orientation forward on 2 cores); fp32
    """Arithmetic of the baselines' Q-networks, in training and (kept in the checkpoint) in evaluation: "bf16" (the
    dense trunk in bfloat16 under autocast, the 1x1 head and so every Q value in float32; ``epg.precision``) or
    "fp32". A difference from both papers, which train in float32."""

    def validate(self) -> BaselineSettings:
        from epg.precision import check_precision

        check_precision(self.precision, "baselines.precision")
        if self.workers < 0:
            raise ValueError(f"baselines.workers must be >= 0 (got {self.workers}); 0 = all cores")
        if self.steps < 0:
            raise ValueError(f"steps must be >= 0 (got {self.steps})")
        if not (0 <= self.grasp_fraction <= 1 and 0 <= self.push_fraction <= 1
                and self.grasp_fraction + self.push_fraction <= 1):
            raise ValueError(f"grasp_fraction and push_fraction must be in [0, 1] with a sum <= 1 "
                             f"(got {self.grasp_fraction}, {self.push_fraction})")
        if not 0 <= self.gamma < 1:
            raise ValueError(f"gamma must be in [0, 1) (got {self.gamma})")
        if not 1 <= self.min_objects <= self.max_objects:
            raise ValueError(f"need 1 <= min_objects <= max_objects (got {self.min_objects}, {self.max_objects})")
        if self.mixed_push_steps < 0:
            raise ValueError(f"mixed_push_steps must be >= 0 (got {self.mixed_push_steps})")
        if self.warm_start_crop_px < 0:
            raise ValueError(f"warm_start_crop_px must be >= 0 (0: whole images; got {self.warm_start_crop_px})")
        if self.warm_start_steps < 0 or self.warm_start_batch < 1 or self.warm_start_lr <= 0:
            raise ValueError(f"warm_start_steps must be >= 0, warm_start_batch >= 1 and warm_start_lr > 0 (got "
                             f"{self.warm_start_steps}, {self.warm_start_batch}, {self.warm_start_lr})")
        if self.wang_relaxed_grasp and not self.wang_goal_input:
            raise ValueError("baselines.wang_relaxed_grasp needs baselines.wang_goal_input: a goal-agnostic net "
                             "grasping any object would learn that lifting a non-goal object fails")
        if not 1 <= self.gate_min_objects <= self.gate_max_objects:
            raise ValueError(f"need 1 <= gate_min_objects <= gate_max_objects (got {self.gate_min_objects}, "
                             f"{self.gate_max_objects})")
        if self.gate_targets < 0 or not 0 <= self.calibration_success <= 1:
            raise ValueError(f"gate_targets must be >= 0 and calibration_success in [0, 1] (got "
                             f"{self.gate_targets}, {self.calibration_success})")
        if self.alternate_every < 1 or self.replay_size < 1 or self.max_pushes < 0 or self.stale_actions < 1:
            raise ValueError("alternate_every, replay_size and stale_actions must be >= 1, max_pushes >= 0")
        return self

    def epsilon(self, step: int) -> float:
        frac = min(1.0, step / max(1, self.steps))
        return self.epsilon_start + frac * (self.epsilon_end - self.epsilon_start)

    def stage(self, step: int) -> str:
        """"grasp", "push", "alternate_grasp" or "alternate_push" at a training step."""
        g, p = round(self.grasp_fraction * self.steps), round((self.grasp_fraction + self.push_fraction) * self.steps)
        if step < g:
            return "grasp"
        if step < p:
            return "push"
        return "alternate_grasp" if ((step - p) // self.alternate_every) % 2 else "alternate_push"
