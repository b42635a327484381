"""Lifting the left leg without falling: the paper's second experiment on MuJoCo's humanoid.

The model is the humanoid of gymnasium's MuJoCo environments (``Humanoid-v5``: 17 actuated joints;
abdomen 3, per leg hip 3 and knee, per arm shoulder 2 and elbow). The paper's NAO in V-REP is not
available here. Needs the ``mujoco`` extra: ``pip install "groupps[mujoco]"``.

The model is changed in two ways, both because the original does not stand still (measured: holding
its initial pose it falls within 1.5 s, with every servo gain tried from kp = 0.5 to 10 gear, under
RK4 and implicitfast): its ball feet are made flat boxes (the NAO has flat feet; the humanoid has no
ankles, so on balls it can only balance by constant feedback), and it starts with its soles on the
ground instead of 11 cm above it. The soles are 30 x 16 cm by default (``foot_size``), sized like the
NAO's relative to its stance: standing, the robot's centre of mass is 9 cm from each sole's centre,
1 cm outside the sole's inner edge, as the NAO's is 0.5 cm outside its 9 cm wide soles. The first
versions of this task had 22 x 10 cm soles (``SMALL_FOOT_SIZE``, a small human foot: the mass 4 cm
outside the inner edge), on which no method lifted the leg and stayed up (see docs/leglift.md).

Control: a controller K (17, p) gives at each of the T = 15 control points (every 0.1 s, 1.5 s in
all) joint-position targets ``q0 + s K phi_t`` around the standing pose ``q0``, with ``s`` the
``action_scale`` (0.25 rad per unit by default: the methods start exploring with a variance of about
1 per entry, and a radian of noise on every joint topples the robot in nearly every rollout),
linearly interpolated in between and clipped to the joint ranges; phi_t are 4 Gaussian time
features by default. The last targets are then held for 2 s more (20 points), so that a pose which
only falls after the motion is seen to fall. The targets are tracked by PD servos:
the model's motors are turned into MuJoCo position actuators (torque = kp (target - q) - kv dq/dt)
with kp = 5 gear and kv = 0.5 gear per joint (gear: the motor's gear in the model) and the motors'
original torque limits (0.4 gear), integrated with MuJoCo's ``implicitfast`` (under the model's RK4
these servos chatter: the explicit damping is unstable at the 3 ms step and the torques sit at their
limits 85% of the time).

Reward, from the head's height h_t (the torso's ``head`` geom) and the heights f_t and g_t of the
lowest corners of the left and the right (standing) sole at the N points of the motion and the hold
(35 with the default hold), relative to their standing values h0, f0 and g0 (measured at the first
point of the zero policy)::

    R = 1/N sum_t exp(-5 |h_t - h0|) exp(-5 max(0, g_t - g0)) (1 + 10 min(max(0, f_t - f0), 0.4))

so R is in (0, 5]: 1 for standing still, 5 for standing on the right foot with the left sole 0.4 m
up, and about exp(-5) per step once the head has moved by a metre. The head is held to its height
both ways and the right foot to the ground because a first version, which only penalised a lower
head, was gamed: rolling onto the back or jumping also lifts the left foot; and the soles' lowest
corners count, not the feet's origins, because on 30 cm soles tilting the left foot onto its toe or
heel raises its origin (measured: 9 of the first 25 runs on these feet ended with it 4 to 13 cm up
and the sole still touching the ground). The reported metric is ``regret = 5 - R`` of the noise-free
policy (lower is better), with the lowest head height, the highest lifts of both soles over the
motion and the hold, the left sole's lift at the end of the hold, and the horizontal distance of the
centre of mass from the right sole's centre at the end.

``balance_margin`` (off by default) multiplies every point by
``exp(-20 max(0, d_t - margin) min(1, lift_t / 0.05))``, d_t that distance: with the left foot up
the centre of mass must be over the right sole, so that a pose that will tip over is paid less
while it still stands.
"""

from __future__ import annotations

import os
from concurrent.futures import ProcessPoolExecutor
from functools import lru_cache
from pathlib import Path
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from groupps.arrays import as_controllers
from groupps.checks import check_integer, check_positive
from groupps.features import gaussian_time_features
from groupps.grouping import Grouping
from groupps.tasks.base import Task

Array = NDArray[np.float64]

os.environ.setdefault("MUJOCO_GL", "egl")  # read by mujoco when it is imported: headless rendering

N_POINTS = 15
HOLD_POINTS = 20  # by default the last targets are held 20 more points (2 s): does the pose stand?
N_FEATURES = 4
ACTION_SCALE = 0.25  # rad of joint target per unit of the controller
POINT_SECONDS = 0.1
SUBSTEPS = 5  # physics steps between target updates: 0.015 s at the model's 0.003 s
MAX_RETURN = 5.0
ROBOT_ROOT = 1  # the torso, the body whose subtree is the whole robot (body 0 is the world)
KP_PER_GEAR, KV_PER_GEAR = 5.0, 0.5
FOOT_SIZE = (0.30, 0.16)  # m, length and width of each sole: NAO-like (see the module's documentation)
SMALL_FOOT_SIZE = (0.22, 0.10)  # m: a small human foot, what the first versions of this task had
FOOT_THICKNESS = 0.05  # m
FOOT_FORWARD = 0.03  # m: the sole's centre ahead of the shin, heel behind it
FIRST_VERSION = {"foot_size": SMALL_FOOT_SIZE, "n_features": 8, "action_scale": 1.0, "hold": 1.0}
"""The settings of this task's first versions, on which no method lifted the leg and stayed up."""
GROUPS = {
    "torso": ("abdomen_y", "abdomen_z", "abdomen_x"),
    "left_arm": ("left_shoulder1", "left_shoulder2", "left_elbow"),
    "right_arm": ("right_shoulder1", "right_shoulder2", "right_elbow"),
    "left_leg": ("left_hip_x", "left_hip_z", "left_hip_y", "left_knee"),
    "right_leg": ("right_hip_x", "right_hip_z", "right_hip_y", "right_knee"),
}


GROUPS_ORDER = tuple(joint for joints in GROUPS.values() for joint in joints)


def model_path() -> Path:
    """The humanoid model file shipped with gymnasium."""
    try:
        import gymnasium
    except ImportError:
        raise ValueError(
            'the humanoid task needs MuJoCo and gymnasium: pip install "groupps[mujoco]"'
        ) from None
    return Path(gymnasium.__file__).parent / "envs" / "mujoco" / "assets" / "humanoid.xml"


def _flat_footed_spec(mujoco, foot_size: tuple[float, float]):
    """The gymnasium model with box feet of ``foot_size`` (length, width; m) and the soles on the
    ground at reset; ``ValueError`` if the soles would overlap."""
    spec = mujoco.MjSpec.from_file(str(model_path()))
    half_height = FOOT_THICKNESS / 2
    for side in ("left", "right"):
        foot = spec.geom(f"{side}_foot")
        sole = foot.pos[2] - foot.size[0]  # the sphere's lowest point, in the foot's frame
        foot.type = mujoco.mjtGeom.mjGEOM_BOX
        foot.size = np.array([foot_size[0] / 2, foot_size[1] / 2, half_height])
        foot.pos = np.array([FOOT_FORWARD, 0.0, sole + half_height])
    # The model starts with its soles this high in the air and would drop onto them at reset.
    model = spec.compile()
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    left, right = (data.geom_xpos[model.geom(f"{side}_foot").id] for side in ("left", "right"))
    if left[1] - right[1] <= foot_size[1]:
        raise ValueError(
            f"feet {foot_size[1]} m wide would overlap: their centres are {left[1] - right[1]:.3f} m apart"
        )
    spec.body("torso").pos[2] -= min(left[2], right[2]) - half_height
    return spec


@lru_cache(maxsize=4)
def _simulator(foot_size: tuple[float, float]):
    """The model with flat feet of ``foot_size`` and PD servos, its data, and the indices used
    (one per process and foot size)."""
    try:
        import mujoco
    except ImportError:
        raise ValueError(
            'the humanoid task needs MuJoCo and gymnasium: pip install "groupps[mujoco]"'
        ) from None

    model = _flat_footed_spec(mujoco, foot_size).compile()
    # Servo damping this stiff is unstable under the model's explicit RK4 at its 3 ms step (the
    # torques chatter between their limits); implicitfast integrates the actuators' damping implicitly.
    model.opt.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    gear = model.actuator_gear[:, 0].copy()
    joints = model.actuator_trnid[:, 0]
    kp, kv = KP_PER_GEAR * gear, KV_PER_GEAR * gear
    model.actuator_gear[:, 0] = 1.0
    model.actuator_gainprm[:, 0] = kp
    model.actuator_biastype[:] = mujoco.mjtBias.mjBIAS_AFFINE
    model.actuator_biasprm[:, :3] = np.stack([np.zeros_like(kp), -kp, -kv], axis=1)
    model.actuator_ctrlrange[:] = model.jnt_range[joints]
    model.actuator_forcelimited[:] = 1
    model.actuator_forcerange[:] = np.stack([-0.4 * gear, 0.4 * gear], axis=1)
    data = mujoco.MjData(model)
    names = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_ACTUATOR, i) for i in range(model.nu)]
    head = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "head")
    soles = (model.geom("left_foot").id, model.geom("right_foot").id)
    qadr = model.jnt_qposadr[joints]
    return mujoco, model, data, names, head, soles, qadr


def _lowest_point(model, data, geom: int) -> float:
    """Height of a box geom's lowest corner (its clearance above the ground)."""
    return float(data.geom_xpos[geom, 2] - np.abs(data.geom_xmat[geom, 6:]) @ model.geom_size[geom])


class Trace(NamedTuple):
    """What a rollout is scored on, at the points of the motion and the hold, shapes (H, T + hold
    points): the height of the head, the heights of the lowest corners of the left and the right
    sole (so that a foot tilted onto its toe or heel is not counted as lifted), and the horizontal
    distance of the robot's centre of mass from the centre of the right sole."""

    head: Array
    left_foot: Array
    right_foot: Array
    support_offset: Array


def _simulate(
    controllers: Array,
    features: Array,
    hold_points: int,
    foot_size: tuple[float, float],
    render: tuple[int, int] | None = None,
) -> tuple[Trace, list[NDArray[np.uint8]]]:
    """The trace of each controller (H, 17, p) on feet of ``foot_size``; with ``render`` (height,
    width), also one RGB frame per point of the first controller."""
    mujoco, model, data, _, head, (left, right), qadr = _simulator(foot_size)
    steps_per_point = round(POINT_SECONDS / (model.opt.timestep * SUBSTEPS))
    low, high = model.actuator_ctrlrange[:, 0], model.actuator_ctrlrange[:, 1]
    heads = np.empty((controllers.shape[0], N_POINTS + hold_points))
    feet, rights, offsets = np.empty_like(heads), np.empty_like(heads), np.empty_like(heads)
    frames = []
    renderer = mujoco.Renderer(model, *render) if render else None
    for h, controller in enumerate(controllers):
        mujoco.mj_resetData(model, data)
        q0 = data.qpos[qadr].copy()
        targets = np.clip(q0 + features @ controller.T, low, high)  # (T, 17)
        previous = q0
        for t in range(N_POINTS + hold_points):
            target = targets[min(t, N_POINTS - 1)]
            for s in range(1, steps_per_point + 1):
                data.ctrl[:] = previous + (target - previous) * s / steps_per_point
                mujoco.mj_step(model, data, nstep=SUBSTEPS)
            previous = target
            heads[h, t] = data.geom_xpos[head, 2]
            feet[h, t] = _lowest_point(model, data, left)
            rights[h, t] = _lowest_point(model, data, right)
            offsets[h, t] = np.hypot(*(data.subtree_com[ROBOT_ROOT, :2] - data.geom_xpos[right, :2]))
            if renderer is not None and h == 0:
                renderer.update_scene(data, camera="track")
                frames.append(renderer.render().copy())
    if renderer is not None:
        renderer.close()
    return Trace(heads, feet, rights, offsets), frames


def _standing_heights(features: Array, foot_size: tuple[float, float]) -> Array:
    """Heights of the head and of the left and right soles' lowest corners at the first control point
    of the zero policy, (3,)."""
    trace, _ = _simulate(np.zeros((1, len(GROUPS_ORDER), features.shape[1])), features, 0, foot_size)
    return np.array([trace.head[0, 0], trace.left_foot[0, 0], trace.right_foot[0, 0]])


def leg_lift_return(trace: Trace, standing: Array, balance_margin: float | None = None) -> Array:
    """The reward of the module's documentation from a trace (H, T + hold points) and the standing
    heights of the head, the left foot and the right foot (3,); shape (H,). With ``balance_margin``
    (m), every point also counts ``exp(-20 max(0, offset - margin) min(1, lift / 0.05))``: the centre
    of mass must be over the right sole once the left foot is up."""
    head0, foot0, right0 = standing
    upright = np.exp(-5.0 * np.abs(trace.head - head0)) * np.exp(
        -5.0 * np.maximum(0.0, trace.right_foot - right0)
    )
    raised = np.maximum(0.0, trace.left_foot - foot0)
    if balance_margin is not None:
        off_support = np.maximum(0.0, trace.support_offset - balance_margin)
        upright = upright * np.exp(-20.0 * off_support * np.minimum(1.0, raised / 0.05))
    return np.mean(upright * (1.0 + 10.0 * np.minimum(raised, 0.4)), axis=1)


def _chunk_rollout(args: tuple[Array, Array, int, tuple[float, float]]) -> Trace:
    return _simulate(*args)[0]


class HumanoidLegLift(Task):
    """The leg-lift task (see the module's documentation).

    Parameters
    ----------
    n_features
        Gaussian time bases over the 15 control points (``features="gaussian"``)
    features
        ``"gaussian"``, the paper's time features; or ``"pose"``, one feature that ramps from
        0 to 1 over the first second and stays at 1: the controller (17, 1) is then a target pose,
        reached slowly and held (17 numbers to search instead of 17 p)
    action_scale
        radians of joint target per unit of the controller's output (with the methods'
        default exploration variance of about 1 per entry, 1 rad topples the robot in nearly every
        rollout)
    workers
        processes for rollouts (1: in this process)
    hold
        seconds the last targets are held after the motion, in steps of 0.1 s
    balance_margin
        if given (m), the return also asks for the centre of mass within this
        horizontal distance of the right sole's centre while the left foot is up (see
        `leg_lift_return`); by default it does not
    foot_size
        length and width of each flat sole (m); ``SMALL_FOOT_SIZE`` is what the first
        versions of this task had
    name
        the registry name
    """

    metric = "regret"
    default_grouping = "five"
    extra_metrics = (
        "head_height_min",
        "left_foot_lift_max",
        "right_foot_lift_max",
        "left_foot_lift_end",
        "support_offset_end",
    )

    def __init__(
        self,
        n_features: int = N_FEATURES,
        workers: int = 1,
        hold: float = HOLD_POINTS * POINT_SECONDS,
        balance_margin: float | None = None,
        name: str = "humanoid",
        features: str = "gaussian",
        action_scale: float = ACTION_SCALE,
        foot_size: tuple[float, float] = FOOT_SIZE,
    ) -> None:
        self.name = name
        if len(foot_size) != 2 or not all(np.isfinite(v) and v > 0 for v in foot_size):
            raise ValueError(f"foot_size must be (length, width) in m, both > 0, got {foot_size}")
        self.foot_size = (float(foot_size[0]), float(foot_size[1]))
        check_integer("workers", workers)
        self.workers = int(workers)
        if not (
            np.isfinite(hold) and hold >= 0 and abs(round(hold / POINT_SECONDS) * POINT_SECONDS - hold) < 1e-9
        ):
            raise ValueError(f"hold must be a multiple of {POINT_SECONDS} s and >= 0, got {hold}")
        self.hold_points = round(hold / POINT_SECONDS)
        if balance_margin is not None and not (np.isfinite(balance_margin) and balance_margin >= 0):
            raise ValueError(f"balance_margin must be None or a distance >= 0, got {balance_margin}")
        self.balance_margin = balance_margin
        names = _simulator(self.foot_size)[3]
        self.joint_names: tuple[str, ...] = tuple(names)
        self.action_dim = len(names)
        if features == "gaussian":
            self.features: Array = gaussian_time_features(
                N_POINTS, np.linspace(1, N_POINTS, n_features), N_POINTS / n_features
            )
        elif features == "pose":
            self.features = np.minimum(np.arange(1, N_POINTS + 1) * POINT_SECONDS, 1.0)[:, None]
        else:
            raise ValueError(f"features must be 'gaussian' or 'pose', got {features!r}")
        check_positive("action_scale", action_scale)
        self.action_scale = float(action_scale)
        index = {n: i for i, n in enumerate(names)}
        self.groupings = {
            "five": Grouping.from_lists([[index[j] for j in joints] for joints in GROUPS.values()], "five"),
            "one": Grouping.from_lists([list(range(self.action_dim))], "one"),
        }
        self.standing = _standing_heights(self.features, self.foot_size)
        """Head, left-foot and right-foot heights of the settled standing pose, (3,)."""

    def trace(self, controllers: Array) -> Trace:
        """The heights and the support offset over the motion and the hold, (H, T + hold points) each."""
        k = as_controllers(controllers, (self.action_dim, self.features.shape[1]))
        k = k * self.action_scale
        if self.workers == 1 or k.shape[0] < 2:
            return _simulate(k, self.features, self.hold_points, self.foot_size)[0]
        chunks = np.array_split(k, min(self.workers, k.shape[0]))
        with ProcessPoolExecutor(max_workers=self.workers) as pool:
            args = [(c, self.features, self.hold_points, self.foot_size) for c in chunks]
            parts = list(pool.map(_chunk_rollout, args))
        return Trace(*(np.vstack(field) for field in zip(*parts, strict=True)))

    def returns(self, controllers: Array) -> Array:
        """Returns (positive) of controllers (H, 17, p), shape (H,)."""
        return leg_lift_return(self.trace(controllers), self.standing, self.balance_margin)

    def evaluate(self, controller: Array) -> dict[str, float]:
        """Regret, return, lowest head height, highest lifts of both soles, the left sole's lift and
        the support offset at the end, of one controller (17, p)."""
        trace = self.trace(np.asarray(controller, dtype=np.float64)[None])
        ret = float(leg_lift_return(trace, self.standing, self.balance_margin)[0])
        return {
            "regret": MAX_RETURN - ret,
            "return": ret,
            "head_height_min": float(trace.head.min()),
            "left_foot_lift_max": float(trace.left_foot.max() - self.standing[1]),
            "right_foot_lift_max": float(trace.right_foot.max() - self.standing[2]),
            "left_foot_lift_end": float(trace.left_foot[0, -1] - self.standing[1]),
            "support_offset_end": float(trace.support_offset[0, -1]),
        }

    def frames(self, controller: Array, height: int = 360, width: int = 480) -> list[NDArray[np.uint8]]:
        """RGB frames (offscreen, ``MUJOCO_GL=egl`` by default) of the controller at every point of
        the motion and the hold."""
        controllers = self.action_scale * np.asarray(controller, dtype=np.float64)[None]
        _, frames = _simulate(controllers, self.features, self.hold_points, self.foot_size, (height, width))
        return frames
