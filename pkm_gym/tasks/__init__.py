"""Tasks as named data, and their seeded sampling.

A ``TaskSpec`` says which joints move, where the others are held, the ranges the
controlled ones are drawn from, and what a viewable configuration must satisfy. The
named variants (the report's 2-DOF arm of Table 2.1, its far landmark, the wrist-bent
3-joint eye-in-hand pose) are chosen by ``task_spec`` from the env's options, which
refuses combinations that could never produce a task. Sampling draws configurations
uniformly within the ranges until every tracked point is in view.

The parts: ``spec`` (the families), ``sampling`` (one arm's tasks), ``given`` (the
configurations an env's reset options give), ``sight`` (posing the arm, lines of sight)
and ``batch_sampling`` (the tasks of a batch of arms).
"""

from pkm_gym.tasks.batch_sampling import sample_task_batch, sample_viewable_batch, viewable_batch
from pkm_gym.tasks.given import given_configuration, joint_rows
from pkm_gym.tasks.sampling import (
    GOAL_DRAWS,
    GOAL_TRIES,
    INIT_TRIES,
    draw_task,
    sample_goal,
    sample_start,
    sample_task,
    sample_viewed_configuration,
)
from pkm_gym.tasks.sight import (
    LOS_CLEARANCE,
    RIM_FRACTION,
    pose,
    sight_rays,
    unoccluded,
    unoccluded_batch,
)
from pkm_gym.tasks.spec import (
    POSE_DEPTH_FACTOR,
    TABLE_2_1_HELD,
    TaskSpec,
    pose_max_depth,
    task_spec,
)

__all__ = [
    "GOAL_DRAWS",
    "GOAL_TRIES",
    "INIT_TRIES",
    "LOS_CLEARANCE",
    "POSE_DEPTH_FACTOR",
    "RIM_FRACTION",
    "TABLE_2_1_HELD",
    "TaskSpec",
    "draw_task",
    "given_configuration",
    "joint_rows",
    "pose",
    "pose_max_depth",
    "sample_goal",
    "sample_start",
    "sample_task",
    "sample_task_batch",
    "sample_viewable_batch",
    "sample_viewed_configuration",
    "sight_rays",
    "task_spec",
    "unoccluded",
    "unoccluded_batch",
    "viewable_batch",
]
