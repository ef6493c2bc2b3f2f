"""The viewer's page without a browser (the view extra): the 3D scene poses the arm and its
ghost where MuJoCo has them and aims the frustum at the markers, the loop pushes a state
when one changed and the controls act on the session, and ``pkm-gym view`` listens on
the loopback address only and stops cleanly on Ctrl-C."""

from __future__ import annotations

import json
import signal
import socket
import subprocess
import sys
import time
import urllib.request

import mujoco
import numpy as np
import pytest

viser = pytest.importorskip("viser")

from conftest import decode_video  # noqa: E402

from pkm_gym.benchmarks.records import EPISODES, read_records  # noqa: E402
from pkm_gym.viewer.app import ViewerApp  # noqa: E402
from pkm_gym.viewer.logged import LoggedEpisode, record_label  # noqa: E402
from pkm_gym.viewer.scene3d import ArmScene, quaternion  # noqa: E402
from pkm_gym.viewer.session import Choice, EpisodeSession  # noqa: E402

THREE = {"n_joints": 3}


def free_port() -> int:
    """A port on 127.0.0.1 that nothing listens on now."""
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


@pytest.fixture
def server():
    server = viser.ViserServer(host="127.0.0.1", port=free_port(), verbose=False)
    yield server
    server.stop()


def _rotation(wxyz: np.ndarray) -> np.ndarray:
    matrix = np.empty(9)
    mujoco.mju_quat2Mat(matrix, np.asarray(wxyz, dtype=float))
    return matrix.reshape(3, 3)


def test_the_scene_poses_the_arm_its_ghost_and_the_frustum(server) -> None:
    session = EpisodeSession(Choice(seed=2), image=False)
    for _ in range(5):
        session.step()
    base = session.env.unwrapped
    scene = ArmScene(server.scene, session.model, session.camera_id, tuple(base.hidden_groups))
    scene.update(session.data, session.goal_data)
    model = session.model
    assert len(scene.arm) > 5
    for group, data in (("arm", session.data), ("goal", session.goal_data)):
        nodes = dict(zip(scene.bodies, scene.nodes[group], strict=True))
        for geom in scene.arm:
            node = nodes[model.geom_bodyid[geom]]
            rotation = _rotation(node.wxyz)
            position = node.position + rotation @ model.geom_pos[geom]
            np.testing.assert_allclose(position, data.geom_xpos[geom], atol=1e-9)
            geom_rotation = rotation @ _rotation(model.geom_quat[geom])
            np.testing.assert_allclose(geom_rotation.ravel(), data.geom_xmat[geom], atol=1e-9)
    assert not np.allclose(session.data.qpos, session.goal_data.qpos)
    # viser's frustum looks along its +z: every tracked marker lies ahead of it.
    forward = _rotation(scene.frustum.wxyz)[:, 2]
    markers = np.array([session.data.site(name).xpos for name in base.point_names])
    assert np.all((markers - scene.frustum.position) @ forward > 0.1)
    np.testing.assert_allclose(quaternion(np.eye(3)), [1, 0, 0, 0])
    session.close()


def test_the_loop_pushes_changed_states_and_the_controls_act(server, tmp_path) -> None:
    session = EpisodeSession(Choice(env_kwargs=THREE, seed=4))
    app = ViewerApp(server, session)
    assert app.tick() and app.updates == 1 and not app.tick()  # nothing new: nothing sent
    assert "iteration 0 " in app.status.content
    app._button("Play")
    for _ in range(3):
        assert app.tick()
    assert app.state.iteration == 3 and "iteration 3 " in app.status.content
    np.testing.assert_array_equal(app.error_plot.data[1], app.state.errors_px)
    assert app.image.image.shape == (480, 640, 3)
    app._button("Step")
    assert not app.playing and session.state().iteration == 4
    app.controller.value = "nope"
    app._control(app._apply)
    assert "not changed" in app.message and session.choice.controller == "pkm"
    app.tick()
    assert "not changed" in app.note.content
    app.controller.value, app.seed.value = "broyden", 7
    app._control(app._apply)
    assert app.message == ""
    assert (session.choice.controller, session.choice.seed) == ("broyden", 7)
    app.tick()
    assert "broyden / seed 7" in app.status.content and "iteration 0 " in app.status.content
    app._button("Play")
    while app.playing:
        app.tick()
    assert session.done and app.state.done
    app.folder.value = str(tmp_path / "saved")
    app._control(app._save)
    assert app.message.startswith("saved the record to")
    (record,) = read_records(tmp_path / "saved" / EPISODES)
    assert (record["controller"], record["seed"]) == ("broyden", 7)
    app._control(app._save_video)
    (video,) = (tmp_path / "saved").glob("*.mp4")
    frames, _ = decode_video(video)
    assert app.message.startswith(f"saved the video to {video}")
    assert len(frames) >= record["iterations"] + 1  # each step's frame, the ends held
    session.close()


def test_a_logged_file_is_stepped_through_and_its_records_picked(server, tmp_path) -> None:
    records = []
    for seed in (1, 2):
        session = EpisodeSession(Choice(env_kwargs=THREE, seed=seed), image=False)
        while session.step():
            pass
        records.append(json.loads(json.dumps(session.record())))
        session.close()
    app = ViewerApp(server, LoggedEpisode(records[0]), records)
    app.tick()
    assert app.status.content.startswith(f"**replay: {record_label(records[0])}")
    app.record_choice.value = record_label(records[1])  # queues the pick, as the page does
    for _ in range(100):
        app.tick()
        if app.source.record is records[1]:
            break
        time.sleep(0.05)
    app._button("Play")
    while app.playing:
        app.tick()
    assert app.state.iteration == records[1]["iterations"]
    assert app.state.errors_px[-1] == pytest.approx(records[1]["final_px"], abs=1e-3)
    app.source.close()


def test_the_command_serves_on_loopback_and_stops_on_ctrl_c() -> None:
    psutil = pytest.importorskip("psutil")
    port = free_port()
    command = [sys.executable, "-m", "pkm_gym.cli", "view", "--port", str(port)]
    process = subprocess.Popen(
        [*command, "--env-kwargs", json.dumps(THREE)],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    announced = ""
    try:
        for line in process.stdout:  # the loop is running once it says where it serves
            if "Ctrl-C to stop" in line:
                announced = line
                break
        deadline, page = time.monotonic() + 120, None
        while page is None and time.monotonic() < deadline and process.poll() is None:
            try:
                with urllib.request.urlopen(f"http://127.0.0.1:{port}/", timeout=5) as reply:
                    page = reply.read()
            except OSError:
                time.sleep(0.5)
        assert page is not None and b"<html" in page.lower()
        listening = [
            connection.laddr
            for connection in psutil.Process(process.pid).net_connections(kind="inet")
            if connection.status == psutil.CONN_LISTEN
        ]
        assert listening and all(address.ip == "127.0.0.1" for address in listening)
        process.send_signal(signal.SIGINT)
        output, _ = process.communicate(timeout=60)
    finally:
        if process.poll() is None:
            process.kill()
            process.communicate()
    assert process.returncode == 0, output
    assert f"http://127.0.0.1:{port}" in announced and "Traceback" not in output
    with pytest.raises(OSError), socket.create_connection(("127.0.0.1", port), timeout=2):
        pass
