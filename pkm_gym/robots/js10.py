"""The Kawasaki Js-10 (approximate: no manufacturer DH table is published): DH table,
joint ranges, base height and model style, with sources."""

from __future__ import annotations

from pkm_gym.kinematics import DEG, MM, DHLink, Robot, z_offset
from pkm_gym.robots.puma560 import PUMA_ARMATURE
from pkm_gym.robots.style import ArmStyle, LinkLook

JS10 = Robot(
    name="js10",
    title_id="Js10",
    title="Kawasaki Js-10",
    links=(
        # APPROXIMATE. Kawasaki publishes no DH table for the Js-10. a, alpha, d come from
        # the one table found, a university course's (EECS 489, Case Western Reserve
        # University, 2012). Its a1 = 100 mm and a2 = 650 mm match Kawasaki's later
        # 10 kg arms (RS010, FS10E).
        # Joint ranges: Kawasaki RS010 ranges (J1 +-160, J2 -105..140, J3 -155..120,
        # J4 +-270, J5 +-145, J6 +-360 deg), adapted to this table's zero pose:
        # - J2: Kawasaki's zero is the upper arm upright, here q2 = -90 deg, so
        #   q2 = J2 - 90 deg gives -195..50 deg.
        # - J3: this table's elbow has no lateral offset (the RS010's side-mounted
        #   forearm, which lets it fold past the upper arm, is not modelled), so the
        #   RS010's 275 deg span is centred on the stretched pose q3 = 90 deg, as the
        #   FGL PUMA range (-45..225) is: -47.5..227.5 deg.
        # - J1, J4, J5, J6: as the RS010 (zero is the straight wrist in both).
        DHLink(a=100.0 * MM, alpha=-90 * DEG, d=0.0 * MM, q_min=-160 * DEG, q_max=160 * DEG),
        DHLink(a=650.0 * MM, alpha=0 * DEG, d=0.0 * MM, q_min=-195 * DEG, q_max=50 * DEG),
        DHLink(a=0.0 * MM, alpha=90 * DEG, d=0.0 * MM, q_min=-47.5 * DEG, q_max=227.5 * DEG),
        DHLink(a=0.0 * MM, alpha=-90 * DEG, d=600.0 * MM, q_min=-270 * DEG, q_max=270 * DEG),
        DHLink(a=0.0 * MM, alpha=90 * DEG, d=0.0 * MM, q_min=-145 * DEG, q_max=145 * DEG),
        DHLink(a=0.0 * MM, alpha=0 * DEG, d=125.0 * MM, q_min=-360 * DEG, q_max=360 * DEG),
    ),
    # Shoulder height 0.43 m: a modelling choice (no published figure for the Js-10),
    # high enough that the arm clears the floor over most of the J2 range.
    base_in_world=z_offset(0.43),
    source=(
        "APPROXIMATE: DH table from a course (EECS 489, Case Western, 2012), joint ranges "
        "adapted from the Kawasaki RS010; shoulder height chosen. No manufacturer table "
        "for the Js-10 is published."
    ),
)

JS10_STYLE = ArmStyle(
    arm_rgba=(0.9, 0.88, 0.82, 1.0),
    accent_rgba=(0.22, 0.22, 0.24, 1.0),
    pedestal_radius=0.19,
    pedestal_top=0.26,
    links=(
        LinkLook(0.17, -0.26, 0.06, 0.08),  # turret J1 and its 100 mm offset
        LinkLook(0.11, -0.13, 0.13, 0.08),  # shoulder J2 and the upper arm
        LinkLook(0.085, -0.11, 0.11, 0.0),  # elbow J3
        LinkLook(0.065, 0.0, 0.16, 0.048),  # forearm (rolls with J4)
        LinkLook(0.045, -0.05, 0.05, 0.0),  # wrist J5
        LinkLook(0.035, 0.0, 0.02, 0.03),  # flange J6
    ),
    # No published masses: MuJoCo derives them from the visual shapes at the density
    # of water.
    inertials=None,
    armature=PUMA_ARMATURE,  # borrowed from the PUMA 560 (no published Js-10 figure)
    # Gains, looks, camera and board placement: modelling choices (gains for stable
    # position control at the 2 ms step; camera and board so the hand and the board
    # are in view over the sampled tasks).
    kp=(2500.0, 5000.0, 1500.0, 150.0, 150.0, 150.0),
    damping=(200.0, 400.0, 100.0, 12.0, 12.0, 12.0),
    fixed_camera_eye=(2.5, -2.3, 2.1),
    fixed_camera_target=(0.3, 0.1, 0.6),
    board_centre=(0.8, 0.2, 0.0),
    notes=(
        "APPROXIMATE: no published masses; MuJoCo derives them from the visual "
        "shapes at the density of water. Armature borrowed from the PUMA 560."
    ),
)
