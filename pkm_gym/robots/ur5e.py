"""The Universal Robots UR5e: DH table, joint ranges, base height and model style, with
sources."""

from __future__ import annotations

import numpy as np

from pkm_gym.kinematics import DEG, MM, DHLink, Robot, z_offset
from pkm_gym.robots.style import ArmStyle, LinkLook

UR5E = Robot(
    name="ur5e",
    title_id="UR5e",
    title="Universal Robots UR5e",
    links=(
        # a, alpha, d: Universal Robots, "DH parameters for calculations of kinematics and
        # dynamics" (support article, UR5e table: standard DH, every theta offset 0).
        # Joint ranges: the UR5e technical specifications, working range +-360 deg on
        # all joints.
        DHLink(a=0.0 * MM, alpha=90 * DEG, d=162.5 * MM, q_min=-360 * DEG, q_max=360 * DEG),
        DHLink(a=-425.0 * MM, alpha=0 * DEG, d=0.0 * MM, q_min=-360 * DEG, q_max=360 * DEG),
        DHLink(a=-392.2 * MM, alpha=0 * DEG, d=0.0 * MM, q_min=-360 * DEG, q_max=360 * DEG),
        DHLink(a=0.0 * MM, alpha=90 * DEG, d=133.3 * MM, q_min=-360 * DEG, q_max=360 * DEG),
        DHLink(a=0.0 * MM, alpha=-90 * DEG, d=99.7 * MM, q_min=-360 * DEG, q_max=360 * DEG),
        DHLink(a=0.0 * MM, alpha=0 * DEG, d=99.6 * MM, q_min=-360 * DEG, q_max=360 * DEG),
    ),
    # Base (frame 0) 0.5 m above the floor: a modelling choice, the arm on a stand.
    base_in_world=z_offset(0.5),
    source=(
        "DH table: Universal Robots, 'DH parameters for calculations of kinematics and "
        "dynamics' (UR5e). Joint ranges: UR5e technical specifications (+-360 deg). "
        "Base height chosen."
    ),
)

UR5E_STYLE = ArmStyle(
    arm_rgba=(0.82, 0.85, 0.88, 1.0),
    accent_rgba=(0.16, 0.42, 0.7, 1.0),
    pedestal_radius=0.08,
    pedestal_top=0.0,  # the stand ends at the base flange (frame 0)
    links=(
        LinkLook(0.064, 0.0, 0.22, 0.0),  # base and shoulder column, J1
        LinkLook(0.064, -0.07, 0.07, 0.05),  # shoulder J2 and the upper arm
        LinkLook(0.052, -0.06, 0.06, 0.04),  # elbow J3 and the forearm
        LinkLook(0.045, -0.045, 0.13, 0.0),  # wrist 1, J4, and its 133 mm offset
        LinkLook(0.045, -0.04, 0.09, 0.0),  # wrist 2, J5
        LinkLook(0.04, -0.04, 0.085, 0.0),  # wrist 3, J6, up to the tool flange
    ),
    # No inertias are published (UR's article gives masses and centres of mass only):
    # MuJoCo derives the masses from the visual shapes at the density of water.
    inertials=None,
    # Armature, gains, looks, camera and board placement: modelling choices (gains for
    # stable position control at the 2 ms step; camera and board so the hand and the
    # board are in view over the sampled tasks).
    armature=(0.5, 0.5, 0.3, 0.1, 0.1, 0.1),
    kp=(1500.0, 3000.0, 1000.0, 100.0, 100.0, 100.0),
    damping=(140.0, 250.0, 70.0, 9.0, 9.0, 9.0),
    fixed_camera_eye=(1.9, -1.75, 1.75),
    fixed_camera_target=(0.0, 0.0, 0.6),
    board_centre=(0.4, 0.0, 0.0),
    notes=(
        "Visual shapes sized from the DH link lengths; no published inertias, so "
        "MuJoCo derives the masses from the shapes at the density of water; armature "
        "and gains chosen for stability."
    ),
    # The 3-joint eye-in-hand task holds J5 at -90 deg (J4 = J6 = 0): the wrist camera
    # then sees the four landmarks from 8.6 % of uniform J1..J3 poses, against 0.7 %
    # with J5 = +90 deg, the PUMA's rule (python -m pkm_gym.benchmarks.checks.design_checks).
    wrist_bent_q=(0.0, 0.0, 0.0, 0.0, -np.pi / 2, 0.0),
    # The report's 2-DOF tasks hold J3 at 90 deg, which folds this arm's elbow (its
    # stretched arm is J3 = 0), and no such pose shows the far landmark to the wrist
    # camera: n_joints=2 is refused.
    report_two_dof=False,
)
