"""Offscreen pictures: a frame of each scene is a real image, and ``takeapart render`` writes a PNG."""

from __future__ import annotations

import math
from pathlib import Path

import mujoco
import numpy as np
import pytest

from takeapart.cli import main
from takeapart.errors import InputError
from takeapart.worlds.sim.bulb_scene import build_bulb_scene
from takeapart.worlds.sim.render import scene_renderer


def test_a_frame_is_an_image_of_the_scene() -> None:
    scene = build_bulb_scene()
    data = mujoco.MjData(scene.model)
    data.qpos[:7] = scene.start_qpos
    mujoco.mj_forward(scene.model, data)
    try:
        renderer = scene_renderer(scene, 160, 120)
    except InputError as exc:  # no EGL on this machine; any other refusal is a failure
        if "offscreen rendering is unavailable" not in str(exc):
            raise
        pytest.skip(str(exc))
    image = renderer.frame(data)
    renderer.close()
    assert image.shape == (120, 160, 3)
    assert image.dtype == np.uint8
    assert image.std() > 10  # not a blank frame


def test_render_command_writes_a_png(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "maze.png"
    status = main(["render", "maze", "--out", str(out), "--width", "200", "--height", "150"])
    if status != 0 and "offscreen rendering is unavailable" in capsys.readouterr().err:
        pytest.skip("no EGL on this machine")
    assert status == 0
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not list(tmp_path.glob(".*.tmp"))


def test_render_command_refuses_an_unknown_task_in_one_line(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["render", "no-such-task", "--out", "x.png"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1
    assert "no-such-task" in err[0]


def test_an_animation_holds_every_image_at_its_pace_in_one_palette() -> None:
    import io

    from PIL import Image

    from takeapart.worlds.sim.render import gif_bytes

    images = []
    for k in range(6):  # a red square moving right over grey
        a = np.full((90, 120, 3), 128, dtype=np.uint8)
        a[30:60, 10 + 15 * k : 40 + 15 * k] = (200, 30, 30)
        images.append(a)
    with Image.open(io.BytesIO(gif_bytes(images, 0.05))) as im:
        assert (im.n_frames, im.size, im.info["duration"], im.info["loop"]) == (6, (120, 90), 50, 0)
        for k in range(6):
            im.seek(k)
            got = np.asarray(im.convert("RGB")).astype(int)
            assert np.abs(got - images[k]).max() <= 8, k  # the palette holds both colours closely
    with Image.open(io.BytesIO(gif_bytes(images, 0.2, width=60))) as im:
        assert (im.size, im.info["duration"]) == ((60, 45), 200)


_RGB = np.zeros((8, 8, 3), dtype=np.uint8)


@pytest.mark.parametrize(
    ("images", "seconds", "width", "match"),
    [
        ([], 0.1, None, "no images"),
        (np.zeros((0, 8, 8, 3), dtype=np.uint8), 0.1, None, "no images"),
        ([_RGB], 0.0, None, "whole number of centiseconds"),
        ([_RGB], 0.01, None, "whole number of centiseconds"),  # browsers show 1 cs as 10
        ([_RGB], 0.033, None, "whole number of centiseconds"),  # would be stored as 0.03
        ([_RGB], math.nan, None, "whole number of centiseconds"),
        ([_RGB, np.zeros((4, 8, 3), dtype=np.uint8)], 0.1, None, "one size"),
        ([np.zeros((8, 8, 3))], 0.1, None, "image 0: expected an .H, W, 3. uint8 image.*float64"),
        ([np.zeros((8, 8, 4), dtype=np.uint8)], 0.1, None, "image 0: expected"),
        ([np.zeros((8, 8), dtype=np.uint8)], 0.1, None, "image 0: expected"),
        ([_RGB], 0.1, 0, "width = 0"),
        ([_RGB], 0.1, 2.5, "width = 2.5"),
        ([_RGB], 0.1, True, "width = True"),
    ],
)
def test_an_animation_refuses_what_it_cannot_show_as_asked(images, seconds, width, match) -> None:
    from takeapart.worlds.sim.render import gif_bytes

    with pytest.raises(ValueError, match=match):
        gif_bytes(images, seconds, width=width)


def test_a_caption_wants_a_colour_image() -> None:
    from takeapart.worlds.sim.render import captioned

    out = captioned(np.zeros((20, 200, 3), dtype=np.uint8), "roll-out 1/6")
    assert out.shape == (20, 200, 3)
    assert out.max() > 200  # white text (anti-aliased) on black
    with pytest.raises(ValueError, match=r"captioned: expected an \(H, W, 3\) uint8 image"):
        captioned(np.zeros((20, 200), dtype=np.uint8), "x")


def test_a_film_keeps_evenly_spaced_pictures_within_its_budget() -> None:
    from takeapart.worlds.sim.render import Film

    clock = [0.0]
    film = Film(lambda: np.full((2, 2, 3), round(clock[0] * 1e3) % 256, dtype=np.uint8), 0.1, max_images=8)
    for k in range(1, 3001):  # 3 s of 1 ms periods
        clock[0] = k * 1e-3
        film.offer(clock[0])
        assert len(film.images) < 8  # room for the last pose
    times = [int(im[0, 0, 0]) for im in film.images]  # ms mod 256 of each kept picture
    # 3 s at 0.1 s would be 30 pictures: halved three times, every 0.8 s from the first offer (1 ms)
    assert film.every == pytest.approx(0.8)
    assert times == [(1 + 800 * j) % 256 for j in range(4)]
    last = film.finish()
    assert len(last) == 5
    assert int(last[-1][0, 0, 0]) == 3000 % 256
    assert film.finish() == last  # the same pictures again, no second last pose
    with pytest.raises(ValueError, match="finished"):
        film.offer(3.5)


def test_a_film_takes_one_picture_a_slot_even_when_the_clock_jumps() -> None:
    from takeapart.worlds.sim.render import Film

    clock = [0.0]
    film = Film(lambda: np.full((1, 1, 3), round(clock[0] * 1e3) % 256, dtype=np.uint8), 1.0)
    for t in (0.0, 0.001, 10.0, *(10.0 + 1e-3 * k for k in range(1, 12)), 11.0, 11.5):
        clock[0] = t
        film.offer(t)
    assert [int(im[0, 0, 0]) for im in film.images] == [0, 10000 % 256, 11000 % 256]


def test_a_film_starts_at_the_first_offer_and_refuses_a_bad_pace() -> None:
    from takeapart.worlds.sim.render import Film

    film = Film(lambda: np.zeros((1, 1, 3), dtype=np.uint8), 0.5)
    film.offer(10.0)
    film.offer(10.4)
    film.offer(10.5)
    assert len(film.images) == 2
    with pytest.raises(ValueError, match="clock = nan"):
        film.offer(math.nan)
    for every, most in ((0.0, 10), (math.nan, 10), (0.1, 2), (0.1, 3.0)):
        with pytest.raises(ValueError, match="Film"):
            Film(lambda: np.zeros((1, 1, 3), dtype=np.uint8), every, most)  # type: ignore[arg-type]


def test_a_film_in_chapters_gives_each_chapter_pictures_as_the_root_of_its_length() -> None:
    """A long first chapter and short ones after it (an exploring roll-out, then learned ones): when the
    film is full, the chapter with the most pictures for its pace is halved, so the long one is thinned
    first and the short ones keep a slower pace; each chapter ends with a picture of its end, and the
    film stays within its budget."""
    from takeapart.worlds.sim.render import Film

    clock = [0.0]
    film = Film(lambda: round(clock[0], 3), 1.0, max_images=40)
    t = 0.0
    for length in (100.0, 10.0, 10.0):  # seconds of each chapter, a step of 0.25 s (exact in binary)
        for _ in range(round(length / 0.25)):
            t += 0.25
            clock[0] = t
            film.offer(t)
            assert len(film.images) < 40  # room for the last pose
        if t < 120.0:
            film.chapter()
    pictures = film.finish()
    assert len(pictures) <= 40
    # 100 s at 4 s (25 pictures), 10 s at 2 s (5): as √100 to √10, within a halving
    assert film.paces == (4.0, 2.0, 2.0)
    first, second, third = [], [], []
    for p in pictures:
        (first if p <= 100.0 else second if p <= 110.0 else third).append(p)
    assert first == [0.25 + 4 * k for k in range(25)] + [100.0]  # and the end of the chapter
    assert second == [100.25 + 2 * k for k in range(5)] + [110.0]
    assert third == [110.25 + 2 * k for k in range(5)] + [120.0]  # the run's last pose


def test_a_film_of_many_chapters_keeps_each_chapter_s_first_picture() -> None:
    from takeapart.worlds.sim.render import Film

    clock = [0.0]
    film = Film(lambda: clock[0], 0.5, max_images=6)
    for k in range(10):  # ten chapters of 2 s
        for j in range(200):
            clock[0] = 2.0 * k + 0.01 * (j + 1)
            film.offer(clock[0])
        if k < 9:
            film.chapter()
    pictures = film.finish()
    assert len(film.paces) == 10
    assert len(pictures) == 20  # a chapter's first picture and its end: more than 6, and no fewer
    assert pictures[::2] == pytest.approx([2.0 * k + 0.01 for k in range(10)])
    with pytest.raises(ValueError, match="finished"):
        film.chapter()


def test_a_long_chapter_after_many_short_ones_is_still_thinned() -> None:
    """Chapters of one picture (and their ends) cannot be thinned: the long chapter after them is,
    though they are the densest."""
    from takeapart.worlds.sim.render import Film

    clock = [0.0]
    film = Film(lambda: clock[0], 1.0, max_images=10)
    t = 0.0
    for _ in range(6):  # six chapters of 0.5 s: one picture each, and its end
        for _ in range(5):
            t += 0.125
            clock[0] = t
            film.offer(t)
        film.chapter()
    for _ in range(8000):  # then 1000 s
        t += 0.125
        clock[0] = t
        film.offer(t)
    pictures = film.finish()
    assert film.paces[:6] == (1.0,) * 6
    assert film.paces[6] >= 512.0
    assert len(pictures) <= 12 + 2  # two a short chapter, and the long one's first picture and end


def test_a_chapter_without_pictures_adds_none() -> None:
    from takeapart.worlds.sim.render import Film

    film = Film(lambda: 0, 1.0)
    film.chapter()
    film.chapter()
    film.offer(0.0)
    assert film.finish() == [0, 0]
    assert film.paces == (1.0, 1.0, 1.0)


def test_a_film_camera_films_every_step_once_and_lets_go() -> None:
    from takeapart.worlds.sim.panda import PandaRobot
    from takeapart.worlds.sim.render import MOTION_FILM, FilmCamera

    robot = PandaRobot(build_bulb_scene())
    with FilmCamera(robot, MOTION_FILM, caption=lambda t: f"{t:.1f} s") as camera:
        with pytest.raises(ValueError, match="watched already"):
            FilmCamera(robot, MOTION_FILM)
        for _ in range(250):
            robot.step()
        pictures = camera.pictures()
    # a picture at 1 ms, 101 ms, 201 ms, and the last pose
    assert [p.shape for p in pictures] == [(360, 480, 3)] * 4
    assert robot.watcher is None
    camera.close()  # again: nothing
    assert len(camera.pictures()) == 4  # the pictures stay
    gif, speed = camera.gif()
    assert gif.startswith(b"GIF89a")
    assert speed == 2.0
    # a camera closed before its pictures were taken says so
    late = FilmCamera(robot, MOTION_FILM)
    robot.step()
    late.close()
    with pytest.raises(ValueError, match="closed before its pictures were taken"):
        late.pictures()
    # closing leaves a watcher that is not its own in place
    other = FilmCamera(robot, MOTION_FILM)
    robot.watch(None)
    robot.watch(print)
    other.close()
    assert robot.watcher is print


def test_a_film_camera_in_chapters_captions_each_chapter_with_its_pace() -> None:
    from takeapart.worlds.sim.panda import PandaRobot
    from takeapart.worlds.sim.render import FilmCamera, FilmSettings

    robot = PandaRobot(build_bulb_scene())
    texts: list[str] = []

    def caption(clock: float) -> str:
        texts.append(f"{clock:.2f} s")
        return texts[-1]

    settings = FilmSettings(every=0.01, max_images=12, size=(160, 120))
    with FilmCamera(robot, settings, caption) as camera:
        for _ in range(200):  # 0.2 s at 0.01 s: thinned to 0.04 s
            robot.step()
        camera.chapter()
        for _ in range(30):  # 0.03 s: at the first pace
            robot.step()
        assert camera.speeds == (0.8, 0.2)  # pace / 0.05 s a picture
        pictures = camera.pictures()
        gif, speed = camera.gif()
    assert speed == 0.8
    assert gif.startswith(b"GIF89a")
    assert len(pictures) <= 12
    plain = FilmCamera(robot, settings, caption)
    robot.step()
    alone = plain.pictures()[0]
    plain.close()
    # the captions are drawn at the end, with the pace: a film in chapters shows more caption than one
    assert np.count_nonzero(pictures[0][:16] != alone[:16]) > 0


@pytest.mark.parametrize(
    ("changes", "match"),
    [
        ({"every": 0.0}, "every"),
        ({"max_images": 2}, "max_images"),
        ({"frame_period": 0.033}, "centiseconds"),
        ({"width": 0}, "width"),
        ({"size": (320, 8)}, "size"),
    ],
)
def test_film_settings_are_refused_when_made_not_when_a_run_ends(changes, match) -> None:
    from takeapart.worlds.sim.render import FilmSettings

    with pytest.raises(ValueError, match=match):
        FilmSettings(**{"every": 0.1, **changes})


def test_an_interrupted_filmed_run_keeps_its_finished_roll_outs_without_a_film() -> None:
    """Ctrl-C during roll-out 2 of a filmed run (raised where the progress callback runs, after roll-out
    1): the run of one roll-out, and no film, which would show the roll-out that did not finish."""
    from takeapart.experiments.disassembly_learning import learn_task
    from takeapart.tasks import load_task

    def ctrl_c(i: int, _stats: object) -> None:
        raise KeyboardInterrupt

    results = learn_task(
        load_task("bulb"), runs=1, episodes=2, seed=3, film=True, on_episode=ctrl_c, keep_on_interrupt=True
    )
    run = results.runs[0]
    assert (results.episodes, run.interrupted_during, len(run.actions)) == (1, 2, 1)
    assert (run.film, run.film_speed) == (None, None)
