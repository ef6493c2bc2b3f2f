"""The UR driver (``hardware.ur_rtde``) against an in-process fake of ur-rtde's two
interfaces (``fake_rtde``): readings, moves and held joints; displacements past a limit
or over max_step, and speeds and accelerations out of range, refused before anything is
sent; a protective stop, a safety stop and a dropped connection mid-episode ending the
servo loop with the outcome named and no command after; the servo loop through the
driver equal, action for action, to the simulated arm's on the same UR5e task; and the
fake's members checked against the real ur-rtde where it is installed."""

from __future__ import annotations

import inspect
import re
import sys
import types

import gymnasium as gym
import numpy as np
import pytest
from fake_rtde import FakeControl, FakeReceive, fake_ur

import pkm_gym  # noqa: F401  (registers the ids)
from pkm_gym import cli, controllers
from pkm_gym.benchmarks.harness.replay import replay_record
from pkm_gym.benchmarks.records import EPISODES, read_records
from pkm_gym.hardware import JointArm, servo, servo_spec
from pkm_gym.hardware.protocols import ArmStoppedError
from pkm_gym.hardware.simulated import SimulatedScene, write_task_frames
from pkm_gym.hardware.ur_rtde import (
    MAX_ACCELERATION,
    MAX_SPEED,
    RTDEControl,
    RTDEReceive,
    URArm,
    connect,
)

ENV_ID = "pkm_gym/UR5eEyeToHand-v0"
TASKS = {"n_joints": 3, "start_within_rad": 1.0, "features": "image"}
START = np.array([0.1, -1.2, 1.0, -0.4, 1.5, 0.2])
MOTION = ("moveJ", "stopScript")  # the control calls that move or stop the arm


def test_reads_the_controlled_joints_and_moves_them_holding_the_others() -> None:
    ur, control, receive = fake_ur(START)
    arm = URArm(control, receive, joints=3, max_step=0.05, speed=0.5, acceleration=0.8)
    assert isinstance(arm, JointArm)
    np.testing.assert_array_equal(arm.read_joints(), START[:3])
    ur.q[3:] += 1e-4  # the held joints drift: each move sends them back
    arm.move_joints(np.array([0.05, -0.02, 0.0]))
    (sent,) = [args for _, name, args in ur.log if name == "moveJ"]
    np.testing.assert_array_equal(sent[0], START + [0.05, -0.02, 0, 0, 0, 0])
    assert sent[1:] == (0.5, 0.8, False)  # speed, acceleration, asynchronous
    np.testing.assert_array_equal(arm.read_joints(), START[:3] + [0.05, -0.02, 0.0])
    np.testing.assert_array_equal(ur.q[3:], START[3:])


def test_a_displacement_past_a_limit_or_over_max_step_is_refused_before_sending() -> None:
    ur, control, receive = fake_ur(START)
    arm = URArm(control, receive, joints=6, max_step=0.05, span=0.1)
    np.testing.assert_allclose(arm.q_high - arm.q_low, 0.2)
    arm.move_joints(np.full(6, 0.05))
    arm.move_joints(np.full(6, 0.05))  # now at the upper limit, start + span
    for bad in (np.full(6, 1e-9), np.full(6, 0.0501) * -1, np.array([np.nan] + [0] * 5)):
        with pytest.raises(ValueError, match="refused, nothing sent"):
            arm.move_joints(bad)
    with pytest.raises(ValueError, match="refused, nothing sent"):
        arm.move_joints(np.zeros(3))
    assert ur.calls().count("moveJ") == 2 and ur.moves == 2
    np.testing.assert_allclose(ur.q, START + 0.1, atol=1e-15)


@pytest.mark.parametrize(
    ("option", "value", "message"),
    [
        ("speed", MAX_SPEED * 1.001, "speed must be in"),
        ("speed", 0.0, "speed must be in"),
        ("speed", float("nan"), "speed must be in"),
        ("acceleration", MAX_ACCELERATION + 1, "acceleration must be in"),
        ("acceleration", -1.0, "acceleration must be in"),
        ("joints", 7, "1 to 6 joints"),
        ("max_step", 0.0, "max_step"),
        ("span", -0.1, "span"),
    ],
)
def test_speeds_accelerations_and_options_out_of_range_are_refused_before_any_call(
    option, value, message
) -> None:
    ur, control, receive = fake_ur(START)
    with pytest.raises(ValueError, match=message):
        URArm(control, receive, **{option: value})
    assert ur.log == []
    if option != "span":  # checked before ur-rtde is even imported
        with pytest.raises(ValueError, match=message):
            connect("192.0.2.1", **{option: value})


def test_the_largest_speed_and_acceleration_are_ur_rtdes_own() -> None:
    ur, control, receive = fake_ur(START)
    arm = URArm(control, receive, speed=MAX_SPEED, acceleration=MAX_ACCELERATION)
    arm.read_joints()
    arm.move_joints(np.full(6, 0.01))  # the fake raises as ur-rtde does beyond them
    assert ur.moves == 1


def _stopped_log(ur) -> list[str]:
    """The calls after the last moveJ."""
    calls = ur.calls()
    return calls[len(calls) - calls[::-1].index("moveJ") :]


@pytest.mark.parametrize(
    ("faults", "outcome", "moves"),
    [
        ({"protective_stop_at": 2}, "protective_stop", 2),
        ({"drop_at": 2}, "connection_lost", 2),
        ({"drop_after": 1}, "connection_lost", 1),
    ],
)
def test_a_stop_is_named_latched_and_nothing_is_sent_after_it(faults, outcome, moves) -> None:
    ur, control, receive = fake_ur(START, **faults)
    arm = URArm(control, receive, joints=6)
    with pytest.raises(ArmStoppedError) as stop:
        for _ in range(5):
            arm.read_joints()
            arm.move_joints(np.full(6, 0.02))
    assert stop.value.outcome == outcome and arm.stopped is stop.value
    assert ur.calls().count("moveJ") == moves
    logged = len(ur.log)
    for call in (arm.read_joints, lambda: arm.move_joints(np.zeros(6))):
        with pytest.raises(ArmStoppedError) as again:
            call()
        assert again.value is stop.value
    assert len(ur.log) == logged  # latched: the arm is not even asked
    arm.close()
    after = _stopped_log(ur)
    assert not set(after) & set(MOTION)
    assert after[-2:] == ["disconnect", "disconnect"]


@pytest.mark.parametrize(
    ("mode", "outcome", "named"),
    [
        (5, "safety_stop", "SAFEGUARD_STOP"),
        (7, "emergency_stop", "emergency"),
        (9, "safety_stop", "FAULT"),
    ],
)
def test_a_safety_mode_other_than_normal_or_reduced_stops_the_arm(mode, outcome, named) -> None:
    ur, control, receive = fake_ur(START)

    def fault(q):
        if ur.moves == 2:
            ur.safety_mode = mode

    ur.on_move = fault
    arm = URArm(control, receive)
    arm.move_joints(np.full(6, 0.01))
    with pytest.raises(ArmStoppedError, match=named) as stop:
        arm.move_joints(np.full(6, 0.01))
    assert stop.value.outcome == outcome and ur.moves == 2
    ur2, control2, receive2 = fake_ur(START, safety_mode=2)
    URArm(control2, receive2).move_joints(np.full(6, 0.01))
    assert ur2.moves == 1


def test_a_move_that_fails_with_the_arm_normal_is_move_failed() -> None:
    class Refusing(FakeControl):
        def moveJ(self, q, speed=1.05, acceleration=1.4, asynchronous=False) -> bool:  # noqa: N802
            super().moveJ(q, speed, acceleration, asynchronous)
            return False  # e.g. the control script was stopped from the pendant

    ur, _, receive = fake_ur(START)
    arm = URArm(Refusing(ur), receive)
    with pytest.raises(ArmStoppedError, match="moveJ returned False") as stop:
        arm.move_joints(np.full(6, 0.01))
    assert stop.value.outcome == "move_failed"


def test_an_arm_in_a_stop_is_not_started() -> None:
    ur, control, receive = fake_ur(START, safety_mode=3)
    with pytest.raises(ArmStoppedError, match="protective stopped at the start"):
        URArm(control, receive)
    assert "moveJ" not in ur.calls()


def test_closing_a_running_arm_stops_its_control_script_and_disconnects() -> None:
    ur, control, receive = fake_ur(START)
    URArm(control, receive).close()
    assert ur.calls()[-3:] == ["stopScript", "disconnect", "disconnect"]


def _driven_by_fake(scene: SimulatedScene, **faults):
    """A URArm on a fake controller whose joints are the simulated arm's."""
    ur, control, receive = fake_ur(scene.arm.data.qpos[:6], on_move=scene.arm.place, **faults)
    return ur, URArm(control, receive, joints=3)


def _record(record: dict, seed: int) -> dict:
    keys = {"env": ENV_ID, "env_kwargs": TASKS, "suite": "ur", "controller": "pkm"}
    return keys | {"seed": seed} | record


def test_the_servo_loop_through_the_driver_equals_the_simulated_arms() -> None:
    env = gym.make(ENV_ID, **TASKS)
    for seed in (0, 1):
        scene = SimulatedScene(env, seed)
        reference = servo(
            controllers.make("pkm", servo_spec(scene.arm, scene.camera)),
            scene.arm,
            scene.camera,
            scene.goal_px,
        )
        scene = SimulatedScene(env, seed)
        ur, arm = _driven_by_fake(scene)
        record = servo(
            controllers.make("pkm", servo_spec(arm, scene.camera)), arm, scene.camera, scene.goal_px
        )
        assert reference["success"] and record["success"] and record["arm_stop"] is None
        assert record["steps"] == reference["steps"]
        assert record["errors_px"] == reference["errors_px"]
        assert ur.moves == record["iterations"]
        np.testing.assert_array_equal(ur.q[3:], scene.arm.data.qpos[3:6])


@pytest.mark.parametrize(
    ("faults", "outcome"),
    [({"protective_stop_at": 5}, "protective_stop"), ({"drop_at": 5}, "connection_lost")],
)
def test_a_stop_mid_episode_ends_the_servo_loop_named_with_no_command_after(
    faults, outcome
) -> None:
    env = gym.make(ENV_ID, **TASKS)
    scene = SimulatedScene(env, 0)
    ur, arm = _driven_by_fake(scene, **faults)
    controller = controllers.make("pkm", servo_spec(arm, scene.camera))
    record = _record(servo(controller, arm, scene.camera, scene.goal_px), 0)
    assert record["failure"] == outcome and not record["success"]
    assert record["iterations"] == 4 and record["arm_stop"]["step"] == 4
    assert "during a move" in record["arm_stop"]["detail"]
    assert ur.calls().count("moveJ") == 5
    assert not set(_stopped_log(ur)) & set(MOTION)
    replayed = replay_record(record)  # the log is whole: the stopped step left out
    assert replayed.same and replayed.steps == 4 and replayed.outcome == ()


def test_servo_cli_drives_a_ur_through_ur_rtde_and_disconnects(tmp_path, monkeypatch, capsys):
    env = gym.make(ENV_ID, **TASKS)
    (tmp_path / "frames").mkdir()
    write_task_frames(env, 0, tmp_path / "goal.png", tmp_path / "frames" / "start.png")
    base = env.unwrapped
    ur, control, receive = fake_ur(base.data.qpos[:6])
    hosts = []

    def interface(made):
        return lambda host: hosts.append(host) or made

    monkeypatch.setitem(
        sys.modules, "rtde_control", types.SimpleNamespace(RTDEControlInterface=interface(control))
    )
    monkeypatch.setitem(
        sys.modules, "rtde_receive", types.SimpleNamespace(RTDEReceiveInterface=interface(receive))
    )
    common = ["servo", "--camera", str(tmp_path / "frames"), "--goal", str(tmp_path / "goal.png")]
    status = cli.main(
        [*common, "--arm", "ur:192.0.2.7", "--joints", "3", "--speed", "0.3"]
        + ["--out", str(tmp_path / "run")]
    )
    out = capsys.readouterr().out
    assert status == 0 and hosts == ["192.0.2.7", "192.0.2.7"]
    (record,) = read_records(tmp_path / "run" / EPISODES)
    assert record["failure"] == "source_ended" and record["iterations"] == 1
    assert "UR at 192.0.2.7" in out and "source_ended after 1 step" in out
    assert ur.calls().count("moveJ") == 1
    assert [args[1] for _, name, args in ur.log if name == "moveJ"] == [0.3]
    assert ur.calls()[-3:] == ["stopScript", "disconnect", "disconnect"]
    for bad, message in (("ur:", "ur:HOST"), ("ur5:host", "dry-run or ur:HOST")):
        with pytest.raises(SystemExit) as exit_:
            cli.main([*common, "--arm", bad, "--out", str(tmp_path / "bad")])
        assert exit_.value.code == 2 and message in capsys.readouterr().err
    for argv, message in (
        ([*common, "--arm", "ur:h", "--speed", "4"], "speed must be in"),
        (["servo", "--env", ENV_ID, "--arm", "ur:h"], "not with --env"),
    ):
        with pytest.raises(SystemExit) as exit_:
            cli.main([*argv, "--out", str(tmp_path / "bad")])
        assert exit_.value.code == 2 and message in capsys.readouterr().err
    assert ur.calls().count("moveJ") == 1


def test_without_ur_rtde_the_error_names_the_ur_extra(monkeypatch) -> None:
    monkeypatch.setitem(sys.modules, "rtde_control", None)  # as if not installed
    with pytest.raises(ModuleNotFoundError) as missing:
        connect("192.0.2.1")
    assert 'pip install "pkm-gym[ur]"' in str(cli._named_extra(missing.value))


def _real_signatures(cls) -> dict[str, list[tuple[list[str], str]]]:
    """Each method of a pybind11 class: its overloads' parameter names and return type,
    from the signatures pybind11 writes at the top of each docstring."""
    found: dict[str, list[tuple[list[str], str]]] = {}
    for name, member in vars(cls).items():
        for line in (getattr(member, "__doc__", None) or "").splitlines():
            match = re.match(rf"^(?:\d+\. )?{name}\(self: [\w.]+(?:, (.*))?\) -> (.+)$", line)
            if match:
                params = re.findall(r"(\w+): ", match[1] or "")
                found.setdefault(name, []).append((params, match[2]))
    return found


@pytest.mark.parametrize(
    ("module", "cls", "fake", "protocol"),
    [
        ("rtde_control", "RTDEControlInterface", FakeControl, RTDEControl),
        ("rtde_receive", "RTDEReceiveInterface", FakeReceive, RTDEReceive),
    ],
)
def test_the_fake_has_ur_rtdes_names_parameters_and_return_types(
    module, cls, fake, protocol
) -> None:
    real = _real_signatures(getattr(pytest.importorskip(module), cls))
    members = {n for n in vars(fake) if not n.startswith("_")}
    wanted = {n for n in vars(protocol) if not n.startswith("_")}
    assert wanted <= members, "the driver calls a member the fake lacks"
    for name in members:
        signature = inspect.signature(getattr(fake, name))
        params = [p for p in signature.parameters if p != "self"]
        assert (params, signature.return_annotation) in real[name], name
