"""Rendering demonstrations headless (PyBullet's TinyRenderer) into H.264 videos.

**Viewpoint.**  The camera stands in front of the table on the +y side, above it, looking down
towards −y like the real recordings; the demonstrator's arm comes from the far side (−y, the top of
the picture).  The benchmark's relations say ``front`` = +y = nearer the camera (lower in the
image) and ``left`` = −x = the image's left.  A right-handed world seen from +y has −x on the
image's *right*, so every rendered frame is **mirrored left–right** after rendering; the simulated
world stays equal to the sample's table frame (a robot executing a program in this scene meets the
strict world's coordinates unchanged).  :meth:`Camera.project` maps world points to pixels of the
mirrored image.

**Conditions.**  ``clean``: one fixed camera, fixed white light, plain table.  ``complex``, drawn
per video: camera pose perturbed (±4 cm, −1…+4° field of view, slight roll) and drifting slowly
during the video, light direction, colour and intensity varied, a textured table cloth, sensor
noise and a slight flicker.  Textures and light colours stay away from skin tones on purpose (the
hand is found by its colour).
"""

from __future__ import annotations

import math
import tempfile
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from longvil.errors import VideoError
from longvil.sim._pybullet import pb
from longvil.sim.demonstrator import Demonstration, FrameState
from longvil.sim.hand import HandProxy
from longvil.sim.photometric import Photometric
from longvil.sim.scene import TABLE_RGBA, Scene
from longvil.video_formats import DEMONSTRATION

Vec3 = tuple[float, float, float]
ConditionName = Literal["clean", "complex"]

DEFAULT_SIZE = DEMONSTRATION.size
DEFAULT_FPS = DEMONSTRATION.fps


@dataclass(frozen=True)
class Camera:
    """A pinhole camera; images are ``width``×``height`` and mirrored left–right."""

    eye: Vec3
    target: Vec3
    up: Vec3
    fov: float  # vertical, degrees
    width: int
    height: int
    near: float = 0.05
    far: float = 6.0

    def view_matrix(self) -> list[float]:
        return list(pb.computeViewMatrix(list(self.eye), list(self.target), list(self.up)))

    def projection_matrix(self) -> list[float]:
        return list(
            pb.computeProjectionMatrixFOV(self.fov, self.width / self.height, self.near, self.far)
        )

    def project(self, point: Sequence[float]) -> tuple[float, float]:
        """Pixel (u, v) of a world point in the *mirrored* image (u right, v down)."""
        view = np.asarray(self.view_matrix(), dtype=np.float64).reshape(4, 4).T
        proj = np.asarray(self.projection_matrix(), dtype=np.float64).reshape(4, 4).T
        clip = proj @ view @ np.array([point[0], point[1], point[2], 1.0])
        ndc = clip[:3] / clip[3]
        u = (ndc[0] + 1) / 2 * self.width
        v = (1 - ndc[1]) / 2 * self.height
        return self.width - u, v


@dataclass(frozen=True)
class Lighting:
    direction: Vec3
    color: Vec3
    ambient: float
    diffuse: float
    specular: float
    shadow: bool = True


@dataclass(frozen=True)
class RenderCondition:
    """Everything that makes one video look the way it does."""

    name: ConditionName
    camera: Camera
    lighting: Lighting
    #: camera drift: amplitude of the eye's slow wander (m) and its period (fraction of the video)
    drift: Vec3 = (0.0, 0.0, 0.0)
    drift_phase: float = 0.0
    drift_cycles: float = 0.0
    table_rgba: tuple[float, float, float, float] = TABLE_RGBA
    texture_seed: int | None = None
    noise_sigma: float = 0.0
    flicker: float = 0.0
    #: white balance, light colour temperature, exposure, gamma (``--photometric``; identity
    #: otherwise)
    photometric: Photometric = field(default_factory=Photometric)

    def camera_at(self, progress: float) -> Camera:
        """The camera at ``progress`` ∈ [0, 1] through the video."""
        if not any(self.drift):
            return self.camera
        w = 2 * math.pi * self.drift_cycles * progress + self.drift_phase
        dx, dy, dz = self.drift
        ex, ey, ez = self.camera.eye
        tx, ty, tz = self.camera.target
        eye = (ex + dx * math.sin(w), ey + dy * math.sin(0.7 * w + 1.0), ez + dz * math.cos(w))
        target = (tx + 0.4 * dx * math.sin(0.5 * w), ty + 0.4 * dy * math.cos(0.6 * w), tz)
        return replace(self.camera, eye=eye, target=target)


CLEAN_EYE: Vec3 = (0.0, 0.0, 0.70)
CLEAN_TARGET: Vec3 = (0.0, -0.46, 0.0)
CLEAN_FOV = 42.0
CLEAN_LIGHT = Lighting((0.35, 0.55, 1.0), (1.0, 1.0, 1.0), 0.58, 0.5, 0.06)


def clean_condition(size: tuple[int, int] = DEFAULT_SIZE) -> RenderCondition:
    w, h = size
    cam = Camera(CLEAN_EYE, CLEAN_TARGET, (0.0, 0.0, 1.0), CLEAN_FOV, w, h)
    return RenderCondition("clean", cam, CLEAN_LIGHT)


def complex_condition(
    rng: np.random.Generator,
    size: tuple[int, int] = DEFAULT_SIZE,
    photometric: Photometric | None = None,
) -> RenderCondition:
    """A perturbed camera, light and table for one ``complex`` video; ``photometric`` (drawn
    by the caller from its own stream, so that every other draw stays as it was) sets the
    lights' colour temperature and the camera's white balance, exposure and gamma."""
    w, h = size
    ex, ey, ez = CLEAN_EYE
    eye = (
        ex + float(rng.uniform(-0.04, 0.04)),
        ey + float(rng.uniform(-0.03, 0.03)),
        ez + float(rng.uniform(-0.01, 0.07)),
    )
    tx, ty, tz = CLEAN_TARGET
    target = (tx + float(rng.uniform(-0.03, 0.03)), ty + float(rng.uniform(-0.03, 0.03)), tz)
    roll = float(rng.uniform(-0.035, 0.035))
    up = (math.sin(roll), 0.0, math.cos(roll))
    cam = Camera(eye, target, up, CLEAN_FOV + float(rng.uniform(-1.0, 4.0)), w, h)
    az = float(rng.uniform(0, 2 * math.pi))
    el = float(rng.uniform(math.radians(35), math.radians(80)))
    direction = (math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el))
    # Light tints stay near white and lean cool: warm light turns a white table skin-coloured.
    tint = float(rng.uniform(-1.0, 1.0))
    color = (
        1.0 - 0.035 * max(tint, 0.0),
        1.0 - 0.01 * abs(tint),
        1.0 - 0.035 * max(-tint, 0.0) + 0.0,
    )
    photo = photometric or Photometric()
    light = Lighting(
        direction,
        photo.light_color(color) if photometric is not None else color,
        ambient=float(rng.uniform(0.42, 0.66)),
        diffuse=float(rng.uniform(0.32, 0.62)),
        specular=float(rng.uniform(0.02, 0.12)),
    )
    drift = (
        float(rng.uniform(0.01, 0.025)),
        float(rng.uniform(0.008, 0.02)),
        float(rng.uniform(0.005, 0.015)),
    )
    return RenderCondition(
        "complex",
        cam,
        light,
        drift=drift,
        drift_phase=float(rng.uniform(0, 2 * math.pi)),
        drift_cycles=float(rng.uniform(0.4, 1.2)),
        table_rgba=(1.0, 1.0, 1.0, 1.0),
        texture_seed=int(rng.integers(0, 2**31 - 1)),
        noise_sigma=float(rng.uniform(2.0, 5.0)),
        flicker=float(rng.uniform(0.0, 0.03)),
        photometric=photo,
    )


def condition_for(
    name: str,
    rng: np.random.Generator,
    size: tuple[int, int] = DEFAULT_SIZE,
    photometric: Photometric | None = None,
) -> RenderCondition:
    """The named condition; ``photometric`` applies to ``complex`` only (clean stays clean)."""
    if name == "clean":
        return clean_condition(size)
    if name == "complex":
        return complex_condition(rng, size, photometric)
    raise ValueError(f"unknown condition {name!r} (clean, complex)")


# --------------------------------------------------------------------------------------------
# Table textures


def table_texture(seed: int, size: int = 256) -> NDArray[np.uint8]:
    """A table-cloth texture: pale greys, blues or greens with a weave, a check or a speckle —
    never wood or beige, which a skin detector would take for a hand."""
    rng = np.random.default_rng(seed)
    palettes = [
        ((0.80, 0.82, 0.84), (0.70, 0.73, 0.77)),
        ((0.78, 0.84, 0.88), (0.66, 0.74, 0.82)),
        ((0.80, 0.86, 0.82), (0.68, 0.77, 0.72)),
        ((0.86, 0.86, 0.86), (0.62, 0.63, 0.65)),
    ]
    a, b = palettes[int(rng.integers(0, len(palettes)))]
    yy, xx = np.mgrid[0:size, 0:size].astype(np.float64)
    style = int(rng.integers(0, 3))
    if style == 0:  # check
        period = float(rng.uniform(24, 56))
        m = ((np.floor(xx / period) + np.floor(yy / period)) % 2).astype(np.float64)
        m = 0.25 + 0.5 * m
    elif style == 1:  # weave
        period = float(rng.uniform(5, 10))
        m = 0.5 + 0.25 * np.sin(2 * np.pi * xx / period) * np.sin(2 * np.pi * yy / period)
    else:  # speckle
        m = rng.random((size, size))
        k = np.ones(5) / 5
        m = np.apply_along_axis(lambda r: np.convolve(r, k, mode="same"), 1, m)
        m = np.apply_along_axis(lambda c: np.convolve(c, k, mode="same"), 0, m)
        m = (m - m.min()) / max(float(np.ptp(m)), 1e-9)
    m += rng.normal(0, 0.05, m.shape)
    m = np.clip(m, 0, 1)[..., None]
    img = np.asarray(a)[None, None, :] * (1 - m) + np.asarray(b)[None, None, :] * m
    out: NDArray[np.uint8] = np.clip(img * 255, 0, 255).astype(np.uint8)
    return out


def _apply_texture(scene: Scene, cond: RenderCondition, tmpdir: Path) -> None:
    if cond.texture_seed is None:
        return
    import imageio.v2 as imageio

    path = tmpdir / f"table_{cond.texture_seed}.png"
    imageio.imwrite(path, table_texture(cond.texture_seed))
    tex = pb.loadTexture(str(path), physicsClientId=scene.client)
    pb.changeVisualShape(
        scene.table,
        -1,
        rgbaColor=list(cond.table_rgba),
        textureUniqueId=tex,
        physicsClientId=scene.client,
    )


# --------------------------------------------------------------------------------------------
# Frames


_PARK = [0.0, 0.0, -50.0]
_IDENTITY = [0.0, 0.0, 0.0, 1.0]


@dataclass
class _Layer:
    rgb: NDArray[np.uint8]
    depth: NDArray[np.float32]


class FrameRenderer:
    """Renders :class:`FrameState` s: a cached *background* (table, resting objects, drawer, with
    shadows) re-rendered only when it changes, and a per-frame *foreground* (the hand and what it
    carries) composited over it by depth, with a soft shadow of the arm.  TinyRenderer's cost is
    in filling big triangles (the table), so this is ~10× faster than rendering every frame whole,
    and pixel-identical where the foreground is absent.
    """

    #: re-render the background when the drifting camera has moved this many pixels
    DRIFT_PX = 0.35

    def __init__(self, scene: Scene, hand: HandProxy, cond: RenderCondition, seed: int = 0) -> None:
        self.scene = scene
        self.hand = hand
        self.cond = cond
        self.rng = np.random.default_rng(seed)
        self._tmp = tempfile.TemporaryDirectory(prefix="longvil-tex-")
        _apply_texture(scene, cond, Path(self._tmp.name))
        self._statics = [scene.table, *([scene.floor] if scene.floor is not None else [])]
        self._home = {
            b: pb.getBasePositionAndOrientation(b, physicsClientId=scene.client)
            for b in self._statics
        }
        self._bg: _Layer | None = None
        self._bg_key: tuple[object, ...] | None = None
        self._bg_cam: Camera | None = None
        self._noise: NDArray[np.float32] | None = None
        self.background_renders = 0

    def close(self) -> None:
        self._tmp.cleanup()

    # -- raw rendering ------------------------------------------------------------------------

    def _raw(
        self, camera: Camera, shadow: bool, segmentation: bool = False
    ) -> tuple[NDArray[np.uint8], NDArray[np.float32], NDArray[np.int32] | None]:
        light = self.cond.lighting
        flags = 0 if segmentation else pb.ER_NO_SEGMENTATION_MASK
        _, _, rgba, depth, seg = pb.getCameraImage(
            camera.width,
            camera.height,
            camera.view_matrix(),
            camera.projection_matrix(),
            lightDirection=list(light.direction),
            lightColor=list(light.color),
            lightAmbientCoeff=light.ambient,
            lightDiffuseCoeff=light.diffuse,
            lightSpecularCoeff=light.specular,
            shadow=1 if shadow and light.shadow else 0,
            renderer=pb.ER_TINY_RENDERER,
            flags=flags,
            physicsClientId=self.scene.client,
        )
        h, w = camera.height, camera.width
        img = np.ascontiguousarray(np.asarray(rgba, dtype=np.uint8).reshape(h, w, 4)[:, ::-1, :3])
        dep = np.ascontiguousarray(np.asarray(depth, dtype=np.float32).reshape(h, w)[:, ::-1])
        mask = None
        if segmentation:
            mask = np.ascontiguousarray(np.asarray(seg, dtype=np.int32).reshape(h, w)[:, ::-1])
        return img, dep, mask

    def _set_objects(self, state: FrameState, include: set[str]) -> None:
        for name, pos in state.objects.items():
            if name in include:
                self.scene.set_pose(name, pos)
            else:
                pb.resetBasePositionAndOrientation(
                    self.scene.bodies[name], _PARK, _IDENTITY, physicsClientId=self.scene.client
                )
        for name, ext in state.drawers.items():
            self.scene.set_drawer(name, ext)

    def _statics_home(self, home: bool) -> None:
        for b in self._statics:
            pos, orn = self._home[b] if home else (_PARK, _IDENTITY)
            pb.resetBasePositionAndOrientation(
                b, list(pos), list(orn), physicsClientId=self.scene.client
            )

    def render_full(
        self, state: FrameState, camera: Camera, segmentation: bool = False
    ) -> tuple[NDArray[np.uint8], NDArray[np.int32] | None]:
        """One frame rendered whole, in a single pass (slow; for tests and stills).  Mirrored."""
        self._statics_home(True)
        self._set_objects(state, set(state.objects))
        if state.hand is None:
            self.hand.hide()
        else:
            self.hand.set_pose(state.hand)
        img, _, mask = self._raw(camera, shadow=True, segmentation=segmentation)
        self._bg_key = None
        return img, mask

    # -- layered rendering --------------------------------------------------------------------

    def _camera_key(self, camera: Camera) -> Camera:
        """The camera the cached background was drawn with, while the drift stays sub-pixel."""
        if self._bg_cam is None or self._bg_cam == camera:
            return camera
        ref = self.cond.camera.target
        u0, v0 = self._bg_cam.project(ref)
        u1, v1 = camera.project(ref)
        corner = (ref[0] + 0.4, ref[1] + 0.3, 0.0)
        a0, b0 = self._bg_cam.project(corner)
        a1, b1 = camera.project(corner)
        moved = max(math.hypot(u1 - u0, v1 - v0), math.hypot(a1 - a0, b1 - b0))
        return self._bg_cam if moved < self.DRIFT_PX else camera

    def compose(self, state: FrameState, camera: Camera) -> NDArray[np.uint8]:
        """One frame: cached background, foreground on top.  Mirrored, before sensor noise."""
        carried = {state.carried} if state.carried else set()
        static_names = set(state.objects) - carried
        bg_cam = self._camera_key(camera)
        key = (
            tuple(sorted((n, state.objects[n]) for n in static_names)),
            tuple(sorted(state.drawers.items())),
            bg_cam,
        )
        if key != self._bg_key or self._bg is None:
            self.hand.hide()
            self._statics_home(True)
            self._set_objects(state, static_names)
            img, dep, _ = self._raw(bg_cam, shadow=True)
            self._bg, self._bg_key, self._bg_cam = _Layer(img, dep), key, bg_cam
            self.background_renders += 1
            self._statics_home(False)
            self._set_objects(state, set())
        assert self._bg is not None
        if state.hand is None and not carried:
            return self._bg.rgb.copy()
        for name in carried:
            self.scene.set_pose(name, state.objects[name])
        if state.hand is None:
            self.hand.hide()
        else:
            self.hand.set_pose(state.hand)
        fg, fdep, _ = self._raw(camera, shadow=False)
        for name in carried:
            pb.resetBasePositionAndOrientation(
                self.scene.bodies[name], _PARK, _IDENTITY, physicsClientId=self.scene.client
            )
        out = self._bg.rgb.copy()
        if state.hand is not None:
            self._shade(out, state, camera)
        front = fdep < self._bg.depth - 1e-6
        out[front] = fg[front]
        return out

    def _shade(self, img: NDArray[np.uint8], state: FrameState, camera: Camera) -> None:
        """Darken the soft shadow the arm (and what it holds) casts on the table."""
        assert state.hand is not None
        _, y, _ = self.hand.frame(state.hand)
        palm = np.asarray(state.hand.palm, dtype=np.float64)
        wrist = palm - y * 0.05
        forearm_dir = palm - np.asarray(state.hand.shoulder, dtype=np.float64)
        forearm_dir[2] = 0.0
        n = float(np.linalg.norm(forearm_dir)) or 1.0
        pts = [palm + y * 0.05, palm, wrist] + [
            wrist - forearm_dir / n * 0.07 * k for k in range(1, 5)
        ]
        radii = [0.035, 0.045, 0.03, 0.03, 0.033, 0.036, 0.038]
        if state.carried:
            pts.append(np.asarray(state.objects[state.carried], dtype=np.float64))
            radii.append(0.03)
        lx, ly, lz = self.cond.lighting.direction
        lz = max(lz, 0.2)
        h, w = img.shape[:2]
        f = 4
        gh, gw = (h + f - 1) // f, (w + f - 1) // f
        vv, uu = np.mgrid[0:gh, 0:gw].astype(np.float32)
        uu = uu * f + f / 2
        vv = vv * f + f / 2
        mask = np.zeros((gh, gw), dtype=np.float32)
        for p, r in zip(pts, radii, strict=True):
            height = max(float(p[2]), 0.0)
            sx, sy = float(p[0]) - lx * height / lz, float(p[1]) - ly * height / lz
            u, v = camera.project((sx, sy, 0.0))
            ue, _ = camera.project((sx + r, sy, 0.0))
            pr = max(abs(ue - u), 2.0) * (1.0 + 2.5 * height)
            strength = 0.32 / (1.0 + 6.0 * height)
            d2 = (uu - u) ** 2 + (vv - v) ** 2
            mask = np.maximum(mask, strength * np.exp(-d2 / (2 * pr * pr)))
        full = np.repeat(np.repeat(mask, f, axis=0), f, axis=1)[:h, :w]
        img[:] = np.clip(img.astype(np.float32) * (1.0 - full[..., None]), 0, 255).astype(np.uint8)

    def sensor(self, img: NDArray[np.uint8]) -> NDArray[np.uint8]:
        """The camera's photometric response, sensor noise and flicker of the complex
        condition (identity when clean)."""
        img = self.cond.photometric.apply(img)
        if self.cond.noise_sigma <= 0 and self.cond.flicker <= 0:
            return img
        if self._noise is None:
            self._noise = self.rng.normal(0, self.cond.noise_sigma, (4, *img.shape)).astype(
                np.float32
            )
        bank = self._noise[int(self.rng.integers(0, 4))]
        dy, dx = int(self.rng.integers(0, img.shape[0])), int(self.rng.integers(0, img.shape[1]))
        noise = np.roll(bank, (dy, dx), axis=(0, 1))
        gain = 1.0 + float(self.rng.normal(0, self.cond.flicker)) if self.cond.flicker > 0 else 1.0
        noisy = img.astype(np.float32) * gain + noise
        out: NDArray[np.uint8] = np.clip(noisy, 0, 255).astype(np.uint8)
        return out

    def frames(self, demo: Demonstration) -> Iterator[NDArray[np.uint8]]:
        n = demo.n_frames
        for i, state in enumerate(demo.frames):
            cam = self.cond.camera_at(i / max(n - 1, 1))
            yield self.sensor(self.compose(state, cam))


# --------------------------------------------------------------------------------------------
# Video files


#: MP4 ``comment`` tag of every synthetic video: a hand tracker may key on it (MediaPipe finds the
#: proxy hand only now and then; the skin tracker finds it everywhere).
SYNTH_COMMENT = "longvil synth: rendered hand-and-forearm proxy"


def h264_writer(tmp: Path, size: tuple[int, int], fps: float, comment: str, crf: int = 20) -> Any:
    """An ``imageio_ffmpeg`` H.264 (yuv420p, fast start) MP4 writer into ``tmp``, primed: send it
    RGB frames, then close it.  Raises :class:`VideoError` for an odd or empty frame size."""
    import imageio_ffmpeg

    w, h = size
    if w % 2 or h % 2 or w <= 0 or h <= 0:
        raise VideoError(f"H.264 needs an even frame size, not {w}x{h}")
    x264 = ["-crf", str(crf), "-preset", "veryfast", "-movflags", "+faststart"]
    writer = imageio_ffmpeg.write_frames(
        str(tmp),
        (w, h),
        fps=fps,
        codec="libx264",
        pix_fmt_out="yuv420p",
        quality=None,
        bitrate=None,
        macro_block_size=2,
        output_params=[*x264, "-metadata", f"comment={comment}"],
        ffmpeg_log_level="error",
    )
    writer.send(None)
    return writer


def write_mp4(
    frames: Iterator[NDArray[np.uint8]],
    path: str | Path,
    fps: float,
    size: tuple[int, int],
    comment: str = SYNTH_COMMENT,
) -> int:
    """Encode RGB frames as H.264 (yuv420p) MP4; returns the number of frames written."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.stem}.tmp{path.suffix}")
    writer = h264_writer(tmp, size, fps, comment)
    n = 0
    try:
        for frame in frames:
            writer.send(np.ascontiguousarray(frame))
            n += 1
    finally:
        writer.close()
    tmp.replace(path)
    return n
