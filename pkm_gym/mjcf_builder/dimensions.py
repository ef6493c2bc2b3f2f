"""Where things are in every arm's scene: the hand markers of the standard and the
pose-observable variant (frame 6, m), the cameras, the landmark board and the far
landmark, and the geom groups the renderer hides to leave objects out of a frame."""

from __future__ import annotations

# Hand markers in frame 6 (m): 0-2 an equilateral triangle in the plane z6 = 0.02 (the
# report's three coplanar points), 3 raised 8 cm above it so the four are not coplanar.
MARKER_RADIUS = 0.02
MARKERS_IN_HAND = (
    (0.09, 0.0, 0.02),
    (-0.045, 0.077942286340599, 0.02),
    (-0.045, -0.077942286340599, 0.02),
    (0.06, 0.0, 0.10),
)
# The pose-observable variant's marker frame in frame 6 (m): the same four markers, the
# triangle's radius 0.2 m and the fourth 0.2 m above its plane (the standard ones: 0.09
# and 0.08 m), so that the image fixes depth and the tilts of the hand (docs/environments.md).
POSE_MARKERS_IN_HAND = (
    (0.2, 0.0, 0.02),
    (-0.1, 0.173205080757, 0.02),
    (-0.1, -0.173205080757, 0.02),
    (0.13, 0.0, 0.22),
)
#: The variant's fixed camera: on the standard one's line of sight, at this fraction of
#: its distance to the target it looks at.
POSE_CAMERA_DISTANCE = 0.4
POSE_SUFFIX = "_pose"
# Wrist camera in frame 6 (m): beyond every hand marker, looking along +Z6.
WRIST_CAMERA_POS = (0.0, 0.0, 0.125)
WRIST_CAMERA_FOVY_DEG = 60.0
FIXED_CAMERA_FOVY_DEG = 45.0
# Scene (video) camera relative to the fixed camera: turned about the vertical through
# the fixed camera's target, and at this fraction of its distance.
SCENE_CAMERA_TURN_DEG = 70.0
SCENE_CAMERA_DISTANCE = 0.9

# Geom groups: the renderer hides a group to leave objects out of a feature frame.
GROUP_ARM = 0
GROUP_SCENE = 1
GROUP_MARKERS = 2
GROUP_LANDMARKS = 3
GROUP_FAR_LANDMARK = 4
GROUP_FRAMES = 5

# Landmark board on the floor in front of each arm, landmarks in its plane (0-2) and one
# on a 6 cm post (3), board coordinates in m.
LANDMARK_RADIUS = 0.018
LANDMARKS_ON_BOARD = (
    (0.08, 0.0, 0.0),
    (-0.04, 0.069282032302755, 0.0),
    (-0.04, -0.069282032302755, 0.0),
    (0.0, 0.0, 0.06),
)
# The report's eye-in-hand example (section 2.2.3): one landmark about 10 m from the
# base along y0, here at shoulder height.
FAR_LANDMARK_DISTANCE = 10.0
