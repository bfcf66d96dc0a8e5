"""Rendering of PoseiBoT-Depth-v0 (rov_gym/render.py) and its clips (eval/video.py)."""

import logging
import math
import pickle
import subprocess
import sys
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.error import DependencyNotInstalled
from gymnasium.utils.env_checker import check_env

import rov_gym  # noqa: F401  (registers the env)
from rov_gym.render import (
    DEFAULT_SIZE,
    VEHICLE_COLOR,
    Renderer,
    Snapshot,
    arrow_length,
    draw_frame,
    frame_layout,
)

pytest.importorskip("PIL", reason='rendering needs the "render" extra (Pillow)')
from PIL import Image  # noqa: E402

from rov_gym.eval.video import (  # noqa: E402
    PANEL_GAP,
    record_episode,
    write_episode_video,
    write_side_by_side,
)

THRUST_RGB = (110, 250, 150)


def make(**kw):
    return gym.make("PoseiBoT-Depth-v0", render_mode="rgb_array", **kw)


def with_state(env, depth=None, pitch=None):
    """Put the true state of ``env`` at a depth and pitch (the renderer reads it at render time)."""
    base = env.unwrapped
    s = base.sim_state.state.copy()
    if depth is not None:
        s[2] = depth
    if pitch is not None:
        s[4] = pitch
    base.set_state(s)


def color_pixels(frame, rgb):
    ys, xs = np.nonzero(np.all(frame == np.array(rgb, dtype=np.uint8), axis=-1))
    return xs, ys


def snapshot(**kw):
    base = dict(time=10.0, depth=2.0, pitch=0.0, thrust=(0, 0, 0, 0), reference=[2.0] * 21)
    base.update(kw)
    return Snapshot(**base)


class Hold:
    """An agent that holds one command (tests only need some motion)."""

    def __init__(self, action):
        self.action = np.asarray(action, dtype=np.float32)
        self.resets = 0

    def reset(self):
        self.resets += 1

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        return self.action, state


# ---------------------------------------------------------------- the env's render modes
def test_metadata_declares_modes_and_fps_of_the_control_period():
    env = make(control_period=0.05)
    assert set(env.metadata["render_modes"]) == {"human", "rgb_array"}
    assert env.metadata["render_fps"] == 20
    assert gym.make("PoseiBoT-Depth-v0").metadata["render_fps"] == 10


def test_rgb_array_frames_are_uint8_hxwx3_at_reset_and_after_steps():
    env = make()
    env.reset(seed=0)
    frames = [env.render()]
    for _ in range(3):
        env.step(env.action_space.sample())
        frames.append(env.render())
    for f in frames:
        assert isinstance(f, np.ndarray)
        assert f.dtype == np.uint8
        assert f.shape == (DEFAULT_SIZE[1], DEFAULT_SIZE[0], 3)
    assert not np.array_equal(frames[0], frames[-1])  # the clock at least has moved


def test_check_env_passes_with_rgb_array_without_warnings():
    env = make().unwrapped
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env)


def test_vehicle_is_drawn_at_its_true_depth():
    env = make()
    env.reset(seed=0)
    centroids = {}
    for depth in (1.0, 3.0):
        with_state(env, depth=depth, pitch=0.0)
        xs, ys = color_pixels(env.render(), VEHICLE_COLOR)
        assert xs.size > 300, "the hull should cover a few hundred pixels"
        centroids[depth] = (xs.mean(), ys.mean())
    lay = frame_layout(Snapshot.from_env(env))
    (x1, y1), (x3, y3) = centroids[1.0], centroids[3.0]
    assert y3 - y1 == pytest.approx(2.0 * lay.px_per_m, abs=1.5)
    assert y1 == pytest.approx(lay.y(1.0), abs=3.0)
    assert x1 == pytest.approx(x3, abs=0.5)
    assert x1 == pytest.approx(lay.now_x, abs=3.0)


@pytest.mark.parametrize("pitch_deg", [10.0, -10.0])
def test_positive_pitch_raises_the_nose(pitch_deg):
    frame = draw_frame(snapshot(pitch=math.radians(pitch_deg)))
    lay = frame_layout(snapshot())
    xs, ys = color_pixels(frame, VEHICLE_COLOR)
    nose, tail = ys[xs > lay.now_x + 10].mean(), ys[xs < lay.now_x - 10].mean()
    # screen rows grow downward: a raised nose has smaller rows than the tail
    slope = (tail - nose) / (xs[xs > lay.now_x + 10].mean() - xs[xs < lay.now_x - 10].mean())
    assert math.degrees(math.atan(slope)) == pytest.approx(pitch_deg, abs=2.5)


@pytest.mark.parametrize("thrust", [60.0, -60.0])
def test_vertical_thrust_arrow_points_along_the_force(thrust):
    """T3 > 0 pushes down along z_b: its arrow points down; T3 < 0, up."""
    s = snapshot(thrust=(0.0, 0.0, thrust, 0.0))
    lay = frame_layout(s)
    xs, ys = color_pixels(draw_frame(s), THRUST_RGB)
    t3_x = lay.now_x + s.thruster_positions[2][0] * lay.px_per_m
    t3_y = lay.y(s.depth + s.thruster_positions[2][2])
    near = (np.abs(xs - t3_x) < 8) & (ys > lay.surface_y)  # the header's numbers are green too
    below, above = np.sum(near & (ys > t3_y + 4)), np.sum(near & (ys < t3_y - 4))
    assert (below > 40 and above == 0) if thrust > 0 else (above > 40 and below == 0)
    span = ys[near].max() - ys[near].min()
    assert span == pytest.approx(abs(arrow_length(thrust, 100.0)) * 0.8 * lay.px_per_m, abs=3)


def test_arrow_length_is_signed_monotonic_and_full_at_the_limit():
    lengths = [arrow_length(t, 100.0) for t in (-150, -100, -10, 0, 1, 10, 100, 150)]
    assert lengths == sorted(lengths)
    assert lengths[0] == lengths[1] == -1.0 and lengths[-1] == lengths[-2] == 1.0
    assert lengths[3] == 0.0 and lengths[5] == pytest.approx(math.sqrt(0.1))


def test_same_seed_same_frames():
    frames = []
    for _ in range(2):
        env = make()
        env.reset(seed=4)
        for _ in range(5):
            env.step(np.array([0.3, 0.2]))
        frames.append(env.render())
    assert np.array_equal(frames[0], frames[1])


def test_header_and_status_change_the_frame():
    plain = draw_frame(snapshot())
    assert not np.array_equal(plain, draw_frame(snapshot(), label="PD"))
    with_status = draw_frame(snapshot(status="surfaced"))
    xs, _ = color_pixels(with_status, (255, 96, 84))
    assert xs.size > 50 and color_pixels(plain, (255, 96, 84))[0].size == 0


def test_env_pickles_after_rendering_and_renders_the_same():
    env = make().unwrapped
    env.reset(seed=1)
    env.step(np.array([0.2, 0.2]))
    frame = env.render()
    clone = pickle.loads(pickle.dumps(env))
    assert np.array_equal(clone.render(), frame)


def test_renderer_trail_starts_afresh_at_each_episode():
    env = make()
    renderer = Renderer(env)
    env.reset(seed=0)
    for _ in range(5):
        env.step(np.array([0.5, 0.5]))
        renderer.render("rgb_array")
    assert len(renderer._trail) == 5
    env.reset(seed=0)
    renderer.render("rgb_array")
    assert [k for k, _, _ in renderer._trail] == [0]
    with pytest.raises(ValueError, match="rgb_array"):
        renderer.render("depth_array")


def test_human_mode_without_display_returns_none_and_says_so(caplog):
    import matplotlib

    matplotlib.use("agg")  # what a machine without a display gets
    env = gym.make("PoseiBoT-Depth-v0", render_mode="human")
    env.reset(seed=0)
    with caplog.at_level(logging.WARNING, logger="rov_gym.render"):
        assert env.render() is None
        assert env.render() is None
    assert sum("no window" in r.getMessage() for r in caplog.records) == 1
    env.close()


def test_no_render_mode_imports_and_draws_nothing():
    code = (
        "import sys, numpy as np, gymnasium as gym, rov_gym\n"
        "env = gym.make('PoseiBoT-Depth-v0')\n"
        "env.reset(seed=0)\n"
        "for _ in range(20): env.step(np.zeros(2, np.float32))\n"
        "print(int('rov_gym.render' in sys.modules), int('PIL' in sys.modules),"
        " int(env.unwrapped._renderer is None))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["0", "0", "1"]


def test_missing_pillow_names_the_extra(monkeypatch):
    env = make()
    env.reset(seed=0)
    monkeypatch.setitem(sys.modules, "PIL", None)
    with pytest.raises(DependencyNotInstalled, match=r"rov-gym\[render\]"):
        env.render()


def test_record_video_writes_a_file(tmp_path):
    try:
        import moviepy  # noqa: F401
        from gymnasium.wrappers import RecordVideo
    except ImportError:
        pytest.skip("gymnasium's RecordVideo needs moviepy (pip install moviepy)")
    folder = tmp_path / "videos"
    env = RecordVideo(make(episode_duration=2.0), str(folder), episode_trigger=lambda _: True)
    env.reset(seed=0)
    done = False
    steps = 0
    while not done:
        _, _, term, trunc, _ = env.step(np.array([0.2, 0.2], np.float32))
        done, steps = term or trunc, steps + 1
    env.close()
    assert steps == 20
    videos = list(folder.glob("*.mp4"))
    assert len(videos) == 1 and videos[0].stat().st_size > 1000


# ------------------------------------------------------------------------------ snapshots
def test_snapshot_from_env_matches_info_and_observation():
    env = gym.make("PoseiBoT-Depth-v0", preview_steps=7)
    obs, _ = env.reset(seed=2)
    for _ in range(30):
        obs, _, _, _, info = env.step(np.array([0.4, -0.25], np.float32))
    s = Snapshot.from_env(env, info)
    assert s.time == pytest.approx(info["time"])
    assert s.depth == info["depth"] and s.pitch == info["pitch"]
    assert s.depth_ref == info["depth_ref"]
    assert np.allclose(s.reference, obs[-8:], atol=1e-6) and len(s.reference) == 8
    assert np.array_equal(s.thrust, info["thrust"])
    assert s.command == pytest.approx((0.0, 0.0, 40.0, -25.0))
    assert len(s.reference_past) == 20 and s.reference_past[-1] == env.unwrapped.reference[29]
    assert s.status == ""


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("thrust", (1.0, 2.0, 3.0), r"thrust must have shape \(4,\)"),
        ("depth", float("nan"), "depth must be finite"),
        ("reference", [], "reference must hold at least one"),
        ("thrust_limit", 0.0, "thrust_limit must be > 0"),
        ("command", (0.0, 1.0), r"command must have shape \(4,\)"),
    ],
)
def test_snapshot_rejects_bad_fields_by_name(field, value, message):
    with pytest.raises(ValueError, match=message):
        snapshot(**{field: value})


def test_draw_frame_rejects_bad_size_and_non_snapshots():
    with pytest.raises(ValueError, match="at least 240 x 200"):
        draw_frame(snapshot(), size=(100, 100))
    with pytest.raises(TypeError, match="Snapshot"):
        draw_frame({"depth": 1.0})
    assert draw_frame(snapshot(), size=(320, 240)).shape == (240, 320, 3)


# ---------------------------------------------------------------------------------- clips
def gif_frames(path):
    with Image.open(path) as im:
        return im.n_frames, im.size, im.info.get("duration")


def test_record_episode_and_gif_clip(tmp_path):
    env = gym.make("PoseiBoT-Depth-v0", episode_duration=1.0)
    agent = Hold([0.5, 0.5])
    snaps = record_episode(env, agent, seed=0)
    assert agent.resets == 1 and len(snaps) == 11
    assert snaps[-1].depth > snaps[0].depth  # pushed down
    path = write_episode_video(snaps, tmp_path / "clip.gif", fps=10)
    assert path == tmp_path / "clip.gif"
    assert gif_frames(path) == (11, DEFAULT_SIZE, 100)
    assert [p.name for p in tmp_path.iterdir()] == ["clip.gif"]  # no temporary left


def test_gif_from_frames_keeps_the_picture(tmp_path):
    env = make(episode_duration=0.5)
    env.reset(seed=0)
    frames = [env.render()]
    for _ in range(5):
        env.step(np.array([0.1, 0.1], np.float32))
        frames.append(env.render())
    path = write_episode_video(frames, tmp_path / "f.gif", fps=5)
    with Image.open(path) as im:
        im.seek(3)
        back = np.asarray(im.convert("RGB"))
    # one palette for all frames: the drawing's own colours come back exactly, the rest closely
    hull = np.all(frames[3] == VEHICLE_COLOR, axis=-1)
    assert hull.sum() > 300 and np.all(back[hull] == VEHICLE_COLOR)
    error = np.abs(back.astype(int) - frames[3]).max(axis=-1)
    assert error.mean() < 3.0 and np.mean(error <= 4) > 0.98
    assert gif_frames(path)[2] == 200


def test_side_by_side_clip_has_one_panel_per_agent_and_waits_for_the_longest(tmp_path):
    env = gym.make("PoseiBoT-Depth-v0", episode_duration=1.0)
    runs = {
        "down": record_episode(env, Hold([0.6, 0.6]), seed=0),
        "short": record_episode(env, Hold([0.0, 0.0]), seed=0, max_steps=4),
    }
    path = write_side_by_side(runs, tmp_path / "both.gif", fps=10, panel_size=(300, 240))
    assert gif_frames(path)[:2] == (11, (2 * 300 + PANEL_GAP, 240))
    other = gym.make("PoseiBoT-Depth-v0", episode_duration=1.0, trajectory={"start_depth": 1.0})
    runs["other"] = record_episode(other, Hold([0.0, 0.0]), seed=0)
    with pytest.raises(ValueError, match="different references"):
        write_side_by_side(runs, tmp_path / "bad.gif", fps=10)
    assert not (tmp_path / "bad.gif").exists()


def test_clip_rejects_bad_path_fps_and_frames(tmp_path):
    frame = np.zeros((240, 320, 3), np.uint8)
    with pytest.raises(ValueError, match=r"\.gif"):
        write_episode_video([frame], tmp_path / "clip.avi", fps=10)
    with pytest.raises(ValueError, match="fps"):
        write_episode_video([frame], tmp_path / "clip.gif", fps=0)
    with pytest.raises(ValueError, match="frame 1 has shape"):
        write_episode_video([frame, frame[:10]], tmp_path / "clip.gif", fps=10)
    with pytest.raises(ValueError, match="uint8"):
        write_episode_video([frame.astype(float)], tmp_path / "clip.gif", fps=10)
    with pytest.raises(ValueError, match="empty"):
        write_episode_video([], tmp_path / "clip.gif", fps=10)
    assert list(tmp_path.iterdir()) == []


def test_mp4_clip(tmp_path):
    pytest.importorskip("imageio_ffmpeg", reason="MP4 clips need imageio-ffmpeg")
    import imageio.v3 as iio

    env = gym.make("PoseiBoT-Depth-v0", episode_duration=0.5)
    snaps = record_episode(env, Hold([0.3, 0.3]), seed=0)
    path = write_episode_video(snaps, tmp_path / "clip.mp4", fps=10, size=(321, 241))
    frames = iio.imread(path, plugin="pyav") if _has_pyav() else iio.imread(path)
    assert frames.shape[0] == len(snaps) and frames.shape[1:3] == (242, 322)


def _has_pyav():
    try:
        import av  # noqa: F401
    except ImportError:
        return False
    return True


def test_human_mode_window_shows_each_frame_at_render_fps(monkeypatch):
    """The window code run on a non-interactive backend that is made to pass as interactive."""
    import time

    import matplotlib

    import rov_gym.render as render

    matplotlib.use("agg")
    monkeypatch.setattr(render, "_interactive", lambda backend: True)
    env = gym.make("PoseiBoT-Depth-v0", render_mode="human", control_period=0.05)
    env.reset(seed=0)
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*non-interactive.*")
        assert env.render() is None  # opens the window
        start = time.perf_counter()
        for _ in range(4):
            env.step(np.array([0.5, 0.5], np.float32))
            assert env.render() is None
        elapsed = time.perf_counter() - start
    window = env.unwrapped._renderer._window
    shown = np.asarray(window._image.get_array())
    assert np.array_equal(shown, env.unwrapped._renderer.frame())
    assert elapsed >= 4 * 0.05 * 0.9  # paced to render_fps = 20
    env.close()
    assert env.unwrapped._renderer is None


@pytest.mark.parametrize(
    ("depth", "status"), [(-0.2, "surfaced"), (5.3, "hit the floor"), (2.0, "")]
)
def test_render_without_info_says_when_the_vehicle_left_the_pool(depth, status):
    env = make()
    env.reset(seed=0)
    with_state(env, depth=depth)
    assert Snapshot.from_env(env).status == status
    red = color_pixels(env.render(), (255, 96, 84))[0].size
    assert (red > 50) if status else (red == 0)


def test_clip_module_without_pillow_fails_at_import_naming_the_extra():
    code = (
        "import sys\n"
        "sys.modules['PIL'] = None\n"
        "try:\n"
        "    import rov_gym.eval.video\n"
        "except ImportError as e:\n"
        "    print(e)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert 'pip install "rov-gym[render]"' in out.stdout
