"""The Unimation PUMA 560: DH table, joint ranges, base height and model style, with
sources."""

from __future__ import annotations

from pkm_gym.kinematics import DEG, MM, DHLink, Robot, z_offset
from pkm_gym.robots.style import ArmStyle, Inertial, LinkLook

PUMA560 = Robot(
    name="puma560",
    title_id="Puma560",
    title="Unimation PUMA 560",
    links=(
        # a, alpha, d: Fu, Gonzalez and Lee, "Robotics: Control, Sensing, Vision, and
        # Intelligence" (1987), PUMA 560 table, as the report's Table 2.1 lists it.
        # Joint ranges: the same book's PUMA 560 joint ranges (J1..J6).
        DHLink(a=0.0 * MM, alpha=-90 * DEG, d=0.0 * MM, q_min=-160 * DEG, q_max=160 * DEG),
        DHLink(a=431.8 * MM, alpha=0 * DEG, d=149.09 * MM, q_min=-225 * DEG, q_max=45 * DEG),
        DHLink(a=-20.32 * MM, alpha=90 * DEG, d=0.0 * MM, q_min=-45 * DEG, q_max=225 * DEG),
        DHLink(a=0.0 * MM, alpha=-90 * DEG, d=433.07 * MM, q_min=-110 * DEG, q_max=170 * DEG),
        DHLink(a=0.0 * MM, alpha=90 * DEG, d=0.0 * MM, q_min=-100 * DEG, q_max=100 * DEG),
        DHLink(a=0.0 * MM, alpha=0 * DEG, d=56.25 * MM, q_min=-266 * DEG, q_max=266 * DEG),
    ),
    # Shoulder (frame 0) height above the floor, 0.6718 m: the pedestal of Corke's
    # Puma560 model (Robotics Toolbox for Python, models/DH/Puma560.py).
    base_in_world=z_offset(0.6718),
    source=(
        "DH table and joint ranges: Fu, Gonzalez and Lee (1987), as used by the report "
        "(Table 2.1). Shoulder height: Corke's Puma560 (Robotics Toolbox)."
    ),
)

# Reflected motor inertias Jm * G^2 from Corke's Puma560 (Robotics Toolbox: Jm = 200e-6,
# 200e-6, 200e-6, 33e-6, 33e-6, 33e-6 kg m^2; G = 62.6111, 107.815, 53.7063, 76.0364,
# 71.923, 76.686), rounded.
PUMA_ARMATURE = (0.78, 2.32, 0.58, 0.19, 0.17, 0.19)

PUMA560_STYLE = ArmStyle(
    arm_rgba=(0.86, 0.84, 0.78, 1.0),
    accent_rgba=(0.25, 0.27, 0.3, 1.0),
    pedestal_radius=0.1,
    pedestal_top=0.17,
    links=(
        LinkLook(0.125, -0.17, 0.09, 0.0),  # trunk: J1 drum on the pedestal
        LinkLook(0.105, 0.02, 0.25, 0.082),  # shoulder J2 and the upper arm
        LinkLook(0.075, 0.07, 0.23, 0.03),  # elbow J3
        LinkLook(0.055, -0.06, 0.12, 0.042),  # forearm (rolls with J4)
        LinkLook(0.038, -0.045, 0.045, 0.0),  # wrist J5
        LinkLook(0.03, 0.0, 0.02, 0.028),  # flange J6
    ),
    # Masses and principal inertias: Corke's Puma560 (Armstrong, Khatib and Burdick
    # 1986). Two are invalid as published and were fixed: link 1 has m = 0 and
    # I = (0, 0.35, 0) (only its J1-axis inertia is given), here 1 kg on the J1 axis
    # with I = (0.18, 0.18, 0.35), which leaves the joint dynamics unchanged; link 3's
    # I = (0.066, 0.086, 0.0125) breaks the triangle inequality, here Izz = 0.02, the
    # smallest value that meets it. Corke's centres of mass are in his differently
    # signed DH frames and are not carried over: each centre sits on the link's
    # bone, at the middle of its longest segment.
    inertials=(
        Inertial(1.0, (0.18, 0.18, 0.35)),
        Inertial(17.4, (0.13, 0.524, 0.539)),
        Inertial(4.8, (0.066, 0.086, 0.02)),
        Inertial(0.82, (1.8e-3, 1.3e-3, 1.8e-3)),
        Inertial(0.34, (0.3e-3, 0.4e-3, 0.3e-3)),
        Inertial(0.09, (0.15e-3, 0.15e-3, 0.04e-3)),
    ),
    armature=PUMA_ARMATURE,
    # Gains, looks, camera and board placement: modelling choices (gains for stable
    # position control at the 2 ms step; camera and board so the hand and the board
    # are in view over the sampled tasks).
    kp=(1500.0, 3000.0, 1000.0, 100.0, 100.0, 100.0),
    damping=(140.0, 250.0, 70.0, 9.0, 9.0, 9.0),
    fixed_camera_eye=(1.9, -1.75, 1.75),
    fixed_camera_target=(0.15, 0.1, 0.7),
    board_centre=(0.55, 0.15, 0.0),
    notes="Visual shapes sized from the DH link lengths; gains chosen for stability.",
)
