"""Offscreen pictures of a scene (EGL; no window): frames for reports and ``takeapart render``.

Shadows and multisampling are off by default: about 22 ms a 640 × 480 frame on the 2-core machine
(shadows alone cost about 40 ms).
"""

from __future__ import annotations

import io
import math
import os

os.environ.setdefault("MUJOCO_GL", "egl")

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Generic, TypeVar

import mujoco
import numpy as np
from numpy.typing import NDArray

from takeapart.errors import InputError
from takeapart.io import write_bytes_atomic
from takeapart.worlds.sim.scene import Scene

if TYPE_CHECKING:
    from takeapart.worlds.sim.panda import PandaRobot

P = TypeVar("P")
"""A film's picture: an image, or anything its ``grab`` returns."""

MIN_SIZE = 16
"""Smallest image width and height [px]."""
MAX_SIZE = 4096
"""Largest image width and height [px]: larger offscreen buffers fail in common GL drivers."""


class Renderer:
    """An offscreen renderer of one model with a fixed free camera.

    Args:
        model: the compiled model.
        width, height: image size in pixels (at most the model's offscreen buffer, enlarged if needed).
        shadows: render shadows (slow).
        multisample: antialias (slow).
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        width: int = 640,
        height: int = 480,
        *,
        shadows: bool = False,
        multisample: bool = False,
    ) -> None:
        if not (MIN_SIZE <= width <= MAX_SIZE and MIN_SIZE <= height <= MAX_SIZE):
            raise InputError(
                f"Renderer: width × height = {width} × {height}; expected between {MIN_SIZE} × {MIN_SIZE} "
                f"and {MAX_SIZE} × {MAX_SIZE}"
            )
        model.vis.global_.offwidth = max(model.vis.global_.offwidth, width)
        model.vis.global_.offheight = max(model.vis.global_.offheight, height)
        if not multisample:
            model.vis.quality.offsamples = 0
        self.model = model
        try:
            self._renderer = mujoco.Renderer(model, height=height, width=width)
        except Exception as exc:  # the GL backend's own error types vary
            raise InputError(
                f"offscreen rendering is unavailable ({exc}); export MUJOCO_GL=egl (or osmesa): MuJoCo "
                "reads it once, when first imported, so set it before anything imports mujoco"
            ) from None
        self._option = mujoco.MjvOption()
        self._option.sitegroup[4] = 0
        self._option.geomgroup[3] = 0  # collision-only geoms (the bulb's bore)
        self._shadows = shadows
        self.camera = mujoco.MjvCamera()
        self.camera.type = mujoco.mjtCamera.mjCAMERA_FREE
        # until look_at is called: the whole model, from the front and above
        self.look_at(np.array(model.stat.center, dtype=float), 150.0, -25.0, 1.5 * float(model.stat.extent))

    def look_at(self, target: NDArray[np.float64], azimuth: float, elevation: float, distance: float) -> None:
        """Point the free camera at ``target`` (world, m) from azimuth/elevation [deg] and distance [m]."""
        self.camera.lookat[:] = target
        self.camera.azimuth = azimuth
        self.camera.elevation = elevation
        self.camera.distance = distance

    def frame(self, data: mujoco.MjData) -> NDArray[np.uint8]:
        """Render ``data`` (kinematics must be current, e.g. after a step) to an (H, W, 3) uint8 image."""
        self._renderer.update_scene(data, camera=self.camera, scene_option=self._option)
        self._renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = self._shadows
        return self._renderer.render()

    def close(self) -> None:
        """Release the GL context."""
        self._renderer.close()


def scene_renderer(scene: Scene, width: int = 640, height: int = 480) -> Renderer:
    """A :class:`Renderer` with the scene's own fixed camera."""
    r = Renderer(scene.model, width, height)
    azimuth, elevation, distance, look_at = scene.camera
    target = np.array(scene.object_origin, dtype=float) + np.array(look_at, dtype=float)
    r.look_at(target, azimuth, elevation, distance)
    return r


def render_scene(scene: Scene, out_png: str | Path, width: int = 640, height: int = 480) -> Path:
    """Draw ``scene`` offscreen in its start state and write a PNG (atomically)."""
    data = mujoco.MjData(scene.model)
    data.qpos[:7] = scene.start_qpos
    mujoco.mj_forward(scene.model, data)
    renderer = scene_renderer(scene, width, height)
    try:
        image = renderer.frame(data)
    finally:
        renderer.close()
    return write_bytes_atomic(out_png, png_bytes(image))


class _Chapter(Generic[P]):
    """The pictures of one chapter of a :class:`Film`: its slots of ``every`` seconds from ``start``."""

    __slots__ = ("every", "images", "last", "next", "slots", "start")

    def __init__(self, every: float) -> None:
        self.every = every
        self.images: list[P] = []
        self.slots: list[int] = []
        self.start = 0.0
        self.next = -math.inf
        self.last: P | None = None  # the picture of the pose at the chapter's end

    def take(self, clock: float, picture: P) -> None:
        if self.slots:
            slot = max(self.slots[-1] + 1, math.floor((clock - self.start) / self.every))
        else:
            self.start, slot = clock, 0
        self.images.append(picture)
        self.slots.append(slot)
        self.next = self.start + (slot + 1) * self.every

    def halve(self) -> None:
        """Keep the pictures of every second slot; the slots double."""
        kept = [i for i, s in enumerate(self.slots) if s % 2 == 0]
        self.images = [self.images[i] for i in kept]
        self.slots = [self.slots[i] // 2 for i in kept]
        self.every *= 2.0
        self.next = self.start + (self.slots[-1] + 1) * self.every

    def pictures(self) -> list[P]:
        return self.images if self.last is None else [*self.images, self.last]


class Film(Generic[P]):
    """Snapshots of a run at a steady pace of robot time, in bounded memory, in chapters if asked.

    :meth:`offer` is called with a clock that only goes forward (every control period, say). The clock
    is divided into slots of :attr:`every` seconds from the first offer, and the first offer in each
    slot takes a picture (a clock that jumps over slots leaves them empty). When the film would hold
    ``max_images`` pictures, only those of every second slot are kept and the slots double, so the
    pictures stay evenly spaced in time however long the run: played back at a fixed frame rate, a longer
    run plays faster (:attr:`every` says at what pace it ended). :meth:`finish` adds the last pose; a
    film never holds more than ``max_images`` pictures.

    :meth:`chapter` ends a chapter (a learning run's roll-out) with a picture of the pose then and
    begins the next. Each chapter has its own pace: when the film is full, the chapter with the most
    pictures for its pace (pictures / :attr:`every`) is the one thinned. So a chapter's pictures grow
    with the square root of its length (one four times as long gets twice as many, at twice the pace):
    a long exploring roll-out keeps a fair share of the film, and the short learned ones after it
    play slower than it, not at a pace set by it. A film that fits plays at one pace. With more than
    ``max_images // 2`` chapters, a film may hold two pictures a chapter (its first and its end), more
    than ``max_images``.

    Args:
        grab: takes a picture of the current state (any object: the film only keeps it).
        every: [s] of the clock between two pictures at first.
        max_images: the most pictures (≥ 3).
    """

    def __init__(self, grab: Callable[[], P], every: float, max_images: int = 160) -> None:
        if not (isinstance(every, int | float) and math.isfinite(every) and every > 0):
            raise ValueError(f"Film: every = {every!r}; expected a finite time [s] > 0")
        if isinstance(max_images, bool) or not isinstance(max_images, int) or max_images < 3:
            raise ValueError(f"Film: max_images = {max_images!r}; expected an integer ≥ 3")
        self.grab = grab
        self.first_every = float(every)
        self.max_images = max_images
        self._chapters: list[_Chapter[P]] = [_Chapter(self.first_every)]
        self._count = 0  # pictures held, chapter ends included
        self._next = -math.inf
        self._final: list[P] | None = None

    @property
    def images(self) -> list[P]:
        """The pictures kept so far, chapter by chapter (a chapter's end included)."""
        return [p for c in self._chapters for p in c.pictures()]

    @property
    def every(self) -> float:
        """[s] between two pictures of the chapter under way, now."""
        return self._chapters[-1].every

    @property
    def paces(self) -> tuple[float, ...]:
        """[s] between two pictures of each chapter, now."""
        return tuple(c.every for c in self._chapters)

    def offer(self, clock: float) -> None:
        """Take a picture if the clock [s] has reached a slot that has none yet."""
        if clock < self._next:  # the fast path of nearly every call
            return
        if not math.isfinite(clock):
            raise ValueError(f"Film.offer: clock = {clock!r}; expected a finite time [s]")
        if self._final is not None:
            raise ValueError("Film.offer: the film is finished")
        current = self._chapters[-1]
        current.take(clock, self.grab())
        self._count += 1
        while self._count >= self.max_images:  # room for the last pose
            thinnable = [c for c in reversed(self._chapters) if len(c.images) >= 2]
            if not thinnable:
                break
            # the chapter with the most pictures a pace: the latest of a tie
            densest = max(thinnable, key=lambda c: len(c.images) / c.every)
            self._count -= len(densest.images)
            densest.halve()
            self._count += len(densest.images)
        self._next = current.next

    def chapter(self) -> None:
        """End the chapter under way with a picture of the state now (none if it has no pictures) and
        begin the next, at the first pace."""
        if self._final is not None:
            raise ValueError("Film.chapter: the film is finished")
        current = self._chapters[-1]
        if current.images:
            current.last = self.grab()
            self._count += 1
        self._chapters.append(_Chapter(self.first_every))
        self._next = -math.inf

    def finish(self) -> list[P]:
        """The pictures, the last one of the state now (the run's last pose); the same list again if
        called twice."""
        if self._final is None:
            self._chapters[-1].last = self.grab()
            self._count += 1
            self._final = self.images
        return list(self._final)

    @property
    def finished(self) -> bool:
        """Whether :meth:`finish` has taken the last picture."""
        return self._final is not None


def _rgb_image(image: object, where: str) -> NDArray[np.uint8]:
    """``image`` as an (H, W, 3) uint8 array; ValueError naming ``where`` otherwise."""
    a = np.asarray(image)
    if a.dtype != np.uint8 or a.ndim != 3 or a.shape[2] != 3 or 0 in a.shape:
        raise ValueError(
            f"{where}: expected an (H, W, 3) uint8 image (a rendered frame), got {a.dtype} of shape {a.shape}"
        )
    return a


def _centiseconds(seconds: object, where: str) -> int:
    """``seconds`` as a whole number of centiseconds from 2 to 1000 (a GIF frame's delay)."""
    real = isinstance(seconds, int | float) and math.isfinite(seconds)
    centis = round(100 * seconds) if real else None  # type: ignore[operator]
    if centis is None or not 2 <= centis <= 1000 or abs(100 * seconds - centis) > 1e-6:  # type: ignore[operator]
        raise ValueError(
            f"{where} = {seconds!r}; expected a whole number of centiseconds from 0.02 to 10 s (a GIF "
            "stores centiseconds, and browsers show 0.01 s as 0.1 s)"
        )
    return centis


def _check_width(width: object, where: str) -> None:
    if width is not None and (isinstance(width, bool) or not isinstance(width, int) or width < 1):
        raise ValueError(f"{where} = {width!r}; expected a whole number of pixels ≥ 1")


@dataclass(frozen=True)
class FilmSettings:
    """How a run is filmed: the pace of its pictures, how many at most, and how it plays."""

    every: float
    """[s] of robot time between two pictures at first (a long run's film takes them less often)."""
    max_images: int = 160
    """The most pictures (8 s at 20 a second)."""
    frame_period: float = 0.05
    """[s] each picture is shown for (a whole number of centiseconds, as GIF stores them)."""
    size: tuple[int, int] = (320, 240)
    """(width, height) [px] of the pictures."""
    width: int | None = None
    """[px] width of the GIF, if smaller than the pictures' (scaled down)."""

    def __post_init__(self) -> None:
        """Refuse, by name, settings a film or its GIF would refuse only at the end of a run."""
        Film(lambda: np.zeros((1, 1, 3), dtype=np.uint8), self.every, self.max_images)
        _centiseconds(self.frame_period, "FilmSettings: frame_period")
        _check_width(self.width, "FilmSettings: width")
        w, h = self.size
        if not all(isinstance(v, int) and MIN_SIZE <= v <= MAX_SIZE for v in (w, h)):
            raise ValueError(f"FilmSettings: size = {self.size!r}; expected {MIN_SIZE} to {MAX_SIZE} px each")


MOTION_FILM = FilmSettings(every=0.1, size=(480, 360), width=320)
"""A motion (an assembly, a replay): twice the robot's speed; pictures at the frames' 480 × 360, the GIF
320 px wide (a GIF of 480 px was five times larger)."""

LEARNING_FILM = FilmSettings(every=1.0, max_images=180)
"""A learning run, filmed a roll-out a chapter (:meth:`FilmCamera.chapter`): 20 times the robot's speed
where it fits in 180 pictures (9 s; the bulb's 154 s run of 6 roll-outs, 160 pictures with the end of
each), a long roll-out thinned to a faster pace first. A picture costs 20-27 ms here, so the bulb's
run took 1.4-3.1 s longer filmed, 1.05-1.17 times as long (``benchmarks/film_speed.py``); at 0.25 s and
240 pictures it took 17 s longer."""


class FilmCamera:
    """Films the simulated Panda from now on, a picture at the pace of ``settings``: every step the
    robot takes (its :meth:`~takeapart.worlds.sim.panda.PandaRobot.watch`), whoever steps it (an
    assembly's probing for home too). Use it in a ``with`` block, or call :meth:`close`; the pictures
    (:meth:`pictures`, :meth:`gif`) are taken before it closes. One camera a robot at a time.

    :meth:`chapter` begins a chapter of its own pace (:class:`Film`; a learning run's roll-outs): a
    film of chapters adds each chapter's pace to its captions ("20x": the default font has no "×").

    Args:
        robot: the simulated Panda (it is read, never changed: a filmed run is the same run).
        settings: the pace and the size.
        caption: ``caption(clock)`` the text at each picture's top left, ``clock`` the seconds since
            filming began (None: no caption); it is asked when the picture is taken.
    """

    def __init__(
        self, robot: PandaRobot, settings: FilmSettings, caption: Callable[[float], str] | None = None
    ) -> None:
        from takeapart.worlds.sim.panda import PandaRobot

        if not isinstance(robot, PandaRobot):
            raise InputError(
                f"a film is made on the simulated Panda only (PandaRobot), not {type(robot).__name__}"
            )
        if robot.watcher is not None:
            raise ValueError("FilmCamera: the robot is watched already (one camera a robot at a time)")
        self.robot = robot
        self.settings = settings
        self.caption = caption
        self.clock = 0.0
        self.film: Film[tuple[NDArray[np.uint8], str | None, int]] = Film(
            self._picture, settings.every, settings.max_images
        )
        self.renderer = scene_renderer(robot.scene, *settings.size)
        self._pictures: list[NDArray[np.uint8]] | None = None
        self._closed = False
        robot.watch(self._watch)  # the first picture at the first step

    def _watch(self, clock: float) -> None:
        self.clock = clock
        self.film.offer(clock)

    def _picture(self) -> tuple[NDArray[np.uint8], str | None, int]:
        text = None if self.caption is None else self.caption(self.clock)
        return self.renderer.frame(self.robot.data), text, len(self.film.paces) - 1  # its chapter

    def chapter(self) -> None:
        """End the chapter under way with a picture of the pose now, and begin the next."""
        self.film.chapter()

    @property
    def speeds(self) -> tuple[float, ...]:
        """How many times faster than the robot each chapter plays, now."""
        return tuple(round(e / self.settings.frame_period, 6) for e in self.film.paces)

    def pictures(self) -> list[NDArray[np.uint8]]:
        """The film's pictures, the last of the pose now (:meth:`Film.finish`), captioned (the same
        ones when asked again, after :meth:`close` too)."""
        if self._pictures is None:
            if self._closed and not self.film.finished:
                raise ValueError(
                    "FilmCamera: closed before its pictures were taken; take them before it closes"
                )
            shots = self.film.finish()
            speeds = self.speeds if len(self.film.paces) > 1 else None
            self._pictures = [
                image
                if text is None
                else captioned(image, text if speeds is None else f"{text}   {speeds[chapter]:g}x")
                for image, text, chapter in shots
            ]
        return list(self._pictures)

    def gif(self) -> tuple[bytes, float]:
        """The film as a GIF, and how many times faster than the robot it plays (its fastest chapter:
        :attr:`speeds` gives each)."""
        data = gif_bytes(self.pictures(), self.settings.frame_period, width=self.settings.width)
        return data, max(self.speeds)

    def close(self) -> None:
        """Stop filming and release the renderer (again: nothing)."""
        if self._closed:
            return
        self._closed = True
        if self.robot.watcher == self._watch:
            self.robot.watch(None)
        self.renderer.close()

    def __enter__(self) -> FilmCamera:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def captioned(image: NDArray[np.uint8], text: str) -> NDArray[np.uint8]:
    """A copy of an (H, W, 3) uint8 image with ``text`` in white on a dark band at its top left."""
    from PIL import Image, ImageDraw

    picture = Image.fromarray(_rgb_image(image, "captioned"))
    draw = ImageDraw.Draw(picture)
    _, _, right, bottom = draw.textbbox((6, 4), text)
    draw.rectangle((2, 2, right + 4, bottom + 3), fill=(30, 30, 30))
    draw.text((6, 4), text, fill=(255, 255, 255))
    return np.asarray(picture)


def gif_bytes(
    images: Sequence[NDArray[np.uint8]], frame_seconds: float, *, width: int | None = None
) -> bytes:
    """Encode (H, W, 3) uint8 images, all of one size, as an animated GIF that loops,
    ``frame_seconds`` [s] per image: a whole number of centiseconds from 0.02 s (a GIF stores
    centiseconds, and browsers show 0.01 s and less as 0.1 s).

    One palette of 255 colours for the whole animation, taken from its first, middle and last images
    (a palette per image made the bulb's 40 % larger), no dithering. ``width`` scales the images
    down (Lanczos) to that many pixels wide: a GIF of 480 × 360 frames is about five times the size of
    one of 320 × 240 (Pillow's encoder; matplotlib depends on Pillow too).
    """
    from PIL import Image

    if len(images) == 0:
        raise ValueError("gif_bytes: no images")
    arrays = [_rgb_image(a, f"gif_bytes: image {i}") for i, a in enumerate(images)]
    shapes = {a.shape for a in arrays}
    if len(shapes) > 1:
        raise ValueError(f"gif_bytes: expected images of one size, got {sorted(shapes)}")
    centis = _centiseconds(frame_seconds, "gif_bytes: frame_seconds")
    _check_width(width, "gif_bytes: width")
    frames = [Image.fromarray(a) for a in arrays]
    if width is not None and width < frames[0].width:
        size = (width, max(1, round(frames[0].height * width / frames[0].width)))
        frames = [f.resize(size, Image.Resampling.LANCZOS) for f in frames]
    sample = [frames[0], frames[len(frames) // 2], frames[-1]]
    mosaic = Image.new("RGB", (sample[0].width, sample[0].height * len(sample)))
    for i, f in enumerate(sample):
        mosaic.paste(f, (0, i * f.height))
    palette = mosaic.quantize(colors=255, method=Image.Quantize.MEDIANCUT)
    indexed = [f.quantize(palette=palette, dither=Image.Dither.NONE) for f in frames]
    buf = io.BytesIO()
    indexed[0].save(
        buf,
        format="GIF",
        save_all=True,
        append_images=indexed[1:],
        duration=10 * centis,
        loop=0,
    )
    return buf.getvalue()


def png_bytes(image: NDArray[np.uint8]) -> bytes:
    """Encode an (H, W, 3) uint8 image as PNG (matplotlib's writer, no figure)."""
    import matplotlib.image

    buf = io.BytesIO()
    matplotlib.image.imsave(buf, image, format="png")
    return buf.getvalue()
