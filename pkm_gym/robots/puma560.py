"""The Unimation PUMA 560: DH table, joint ranges and base height, with sources."""

from __future__ import annotations

from pkm_gym.kinematics import DEG, MM, DHLink, Robot, z_offset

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
